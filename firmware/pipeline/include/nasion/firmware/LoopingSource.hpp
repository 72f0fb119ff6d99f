// A replay that never ends (`nasion run --loop`, the soak test): when a recording ends it starts
// again from its first capture, every time later by one loop period, so that the device clocks,
// the pairing, the pacing and the trigger track go on as if the session were endless. The two
// devices share one LoopPeriod (the first to end sets it from its span, rounded up to whole frame
// periods), so the pair keeps its skew across loops. No heap allocation.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "nasion/hal/camera/CaptureSource.hpp"

namespace nasion::firmware {

struct LoopPeriod {
  std::atomic<std::int64_t> us{0};  // 0 until the first device reaches its end
};

class LoopingSource final : public hal::CaptureSource {
 public:
  LoopingSource(std::unique_ptr<hal::CaptureSource> inner, LoopPeriod& period) noexcept
      : m_inner(std::move(inner)), m_period(period) {}

  const hal::SourceInfo& info() const noexcept override { return m_inner->info(); }
  hal::ReadStatus next(hal::PooledCapture& out) noexcept override;
  std::size_t drainEvents(std::span<hal::DataEvent> out) noexcept override;
  hal::SourceCounters counters() const noexcept override { return m_inner->counters(); }
  std::string lastError() const override { return m_inner->lastError(); }
  bool rewind() noexcept override;

  std::uint64_t loops() const noexcept { return m_loops; }

 private:
  std::unique_ptr<hal::CaptureSource> m_inner;
  LoopPeriod& m_period;
  std::int64_t m_offsetUs = 0;                 // added to every time of the current pass
  std::int64_t m_firstUs = -1, m_lastUs = -1;  // of the first pass, as recorded
  std::uint64_t m_loops = 0;
  // Events of the pass that ended, not yet drained when it did (times of that pass).
  static constexpr std::size_t kPending = 256;
  hal::DataEvent m_pending[kPending];
  std::size_t m_pendingCount = 0;
};

}  // namespace nasion::firmware
