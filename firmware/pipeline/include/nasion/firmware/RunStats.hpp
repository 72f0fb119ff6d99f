// The run's statistics: per-frame stage times (written by the track thread), latency and the
// published poses (written by the publish thread), sized at configuration for kMaxFrames; the
// summary's percentiles and its accuracy against a ground truth, computed after the threads end.
#pragma once

#include <atomic>
#include <cstddef>
#include <vector>

#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::firmware {

struct StagePercentiles {
  double p50Ms = 0, p99Ms = 0;
};

struct LatencySummary {
  double p50Ms = 0, p99Ms = 0, maxMs = 0;
};

class RunStats {
 public:
  static constexpr std::size_t kMaxFrames = 1 << 18;  // 2.4 h at 30 Hz; later frames not kept
  static constexpr int kStages = 3;                   // decode, track, pair complete -> tracked

  RunStats();

  // Track thread: the times of frame `seq`.
  void recordStages(std::uint64_t seq, double decodeMs, double trackMs,
                    double untilTrackedMs) noexcept;
  // Publish thread: a published pose and its latency; returns its index.
  std::size_t recordPublished(float latencyMs, const eval::Sample& pose) noexcept;

  std::size_t poses() const noexcept { return m_poses.load(); }
  std::size_t valid() const noexcept { return m_valid.load(); }

  // After the threads end.
  StagePercentiles stage(int k) const;
  LatencySummary latency() const;
  // The published poses against a ground truth (sorted by time first).
  eval::Report compare(const std::vector<eval::Sample>& truth) const;

 private:
  std::size_t kept() const noexcept { return std::min(m_poses.load(), kMaxFrames); }
  std::vector<float> m_latencyMs;
  std::vector<float> m_stageMs[kStages];
  std::vector<eval::Sample> m_published;
  std::atomic<std::size_t> m_poses{0}, m_valid{0};
};

}  // namespace nasion::firmware
