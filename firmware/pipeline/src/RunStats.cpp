#include "nasion/firmware/RunStats.hpp"

#include <algorithm>

namespace nasion::firmware {

namespace {
// The q-quantile of a sorted vector (0 for an empty one).
double quantile(const std::vector<float>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const auto i = static_cast<std::size_t>(q * static_cast<double>(sorted.size()));
  return static_cast<double>(sorted[std::min(sorted.size() - 1, i)]);
}

std::vector<float> sortedPrefix(const std::vector<float>& v, std::size_t n) {
  std::vector<float> s(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n));
  std::sort(s.begin(), s.end());
  return s;
}
}  // namespace

RunStats::RunStats() : m_latencyMs(kMaxFrames), m_published(kMaxFrames) {
  for (auto& v : m_stageMs) v.resize(kMaxFrames);
}

void RunStats::recordStages(std::uint64_t seq, double decodeMs, double trackMs,
                            double untilTrackedMs) noexcept {
  if (seq >= kMaxFrames) return;
  m_stageMs[0][seq] = static_cast<float>(decodeMs);
  m_stageMs[1][seq] = static_cast<float>(trackMs);
  m_stageMs[2][seq] = static_cast<float>(untilTrackedMs);
}

std::size_t RunStats::recordPublished(float latencyMs, const eval::Sample& pose) noexcept {
  const std::size_t n = m_poses.load();
  if (n < kMaxFrames) {
    m_latencyMs[n] = latencyMs;
    m_published[n] = pose;
  }
  if (pose.valid) m_valid.fetch_add(1);
  m_poses.store(n + 1);
  return n;
}

StagePercentiles RunStats::stage(int k) const {
  const std::vector<float> v = sortedPrefix(m_stageMs[k], kept());
  // The median and p99 as the summary has always printed them (index n/2 and n*99/100).
  if (v.empty()) return {};
  return {static_cast<double>(v[v.size() / 2]), static_cast<double>(v[v.size() * 99 / 100])};
}

LatencySummary RunStats::latency() const {
  const std::vector<float> v = sortedPrefix(m_latencyMs, kept());
  return {quantile(v, 0.5), quantile(v, 0.99), v.empty() ? 0.0 : static_cast<double>(v.back())};
}

eval::Report RunStats::compare(const std::vector<eval::Sample>& truth) const {
  std::vector<eval::Sample> poses(m_published.begin(),
                                  m_published.begin() + static_cast<std::ptrdiff_t>(kept()));
  std::sort(poses.begin(), poses.end(),
            [](const eval::Sample& a, const eval::Sample& b) { return a.tUs < b.tUs; });
  return eval::compare(poses, truth);
}

}  // namespace nasion::firmware
