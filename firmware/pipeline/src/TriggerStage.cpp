#include "nasion/firmware/TriggerStage.hpp"

#include <chrono>
#include <thread>

namespace nasion::firmware {

namespace {
constexpr const char* kStorming = "trigger line storming (edges faster than any stimulator)";
constexpr const char* kBackedUp = "pulse records back up: the pulse log cannot keep up";
}  // namespace

bool TriggerStage::hand(hal::gpio::PulseLog::Record kind, const hal::gpio::PulsePose& p,
                        std::int64_t wallNs) noexcept {
  if (m_out == nullptr) return true;
  PulseRecord r{kind, p, wallNs};
  if (m_out->tryPush(r)) return true;
  ++m_counters.recordsDeferred;
  if (m_fault == nullptr) m_fault = kBackedUp;
  return false;
}

void TriggerStage::handEdges() noexcept {
  for (std::size_t k = 0; k < m_pendingCount; ++k) {
    Pending& p = m_pending[(m_pendingHead + k) % kMaxPending];
    if (p.edgeHanded) continue;
    hal::gpio::PulsePose raw;
    raw.seq = p.seq;
    raw.kernelNs = p.kernelNs;
    if (!hand(hal::gpio::PulseLog::Record::Edge, raw, p.wallNs)) return;  // in order: retry later
    p.edgeHanded = true;
  }
}

bool TriggerStage::resolveOldest(const hal::ClockMapper& clock,
                                 const core::PoseHistory& history) noexcept {
  Pending& p = m_pending[m_pendingHead];
  if (!p.edgeHanded) {
    hal::gpio::PulsePose raw;
    raw.seq = p.seq;
    raw.kernelNs = p.kernelNs;
    if (!hand(hal::gpio::PulseLog::Record::Edge, raw, p.wallNs)) return false;
    p.edgeHanded = true;
  }
  const hal::gpio::PulsePose pose =
      hal::gpio::poseAtPulse(p.seq, p.kernelNs, clock, history, m_framePeriodUs);
  if (!hand(hal::gpio::PulseLog::Record::Pose, pose, p.wallNs)) return false;
  if (!pose.valid) ++m_counters.invalidPoses;
  m_pendingHead = (m_pendingHead + 1) % kMaxPending;
  --m_pendingCount;
  return true;
}

void TriggerStage::logConfirm(std::int64_t kernelNs, hal::gpio::PulseLog::Record kind) noexcept {
  hal::gpio::PulsePose raw;
  raw.seq = ++m_confirms;
  raw.kernelNs = kernelNs;
  (void)hand(kind, raw, kernelNs + hal::gpio::wallClockNs() - monotonicNs());
}

void TriggerStage::accept(const hal::gpio::EdgeEvent& e, std::int64_t wallOffsetNs,
                          const hal::ClockMapper& clock,
                          const core::PoseHistory& history) noexcept {
  const hal::gpio::EdgeVerdict v = m_filter.process(e);
  if (v == hal::gpio::EdgeVerdict::Storm) {
    ++m_counters.stormEdges;
    if (m_fault == nullptr || m_fault == kBackedUp) m_fault = kStorming;
    hal::gpio::PulsePose raw;
    raw.seq = m_filter.counters().stormEdges;
    raw.kernelNs = e.kernelNs;
    if (m_out != nullptr) {
      PulseRecord r{hal::gpio::PulseLog::Record::Storm, raw, e.kernelNs + wallOffsetNs};
      if (!m_out->tryPush(r)) ++m_counters.stormRowsLost;  // pulses keep their room: see below
    }
    return;
  }
  if (v != hal::gpio::EdgeVerdict::Pulse) return;
  ++m_counters.pulses;
  if (m_pendingCount == kMaxPending && !resolveOldest(clock, history)) {
    // Full, and the I/O queue too: the oldest pulse cannot be handed over. Counted, a FAULT.
    ++m_counters.pulsesLost;
    m_pendingHead = (m_pendingHead + 1) % kMaxPending;
    --m_pendingCount;
  }
  m_pending[(m_pendingHead + m_pendingCount) % kMaxPending] = {m_filter.pulseSequence(), e.kernelNs,
                                                               e.kernelNs + wallOffsetNs, false};
  ++m_pendingCount;
  handEdges();  // the raw edge goes to the log at once
}

std::size_t TriggerStage::run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                              const core::PoseHistory& history, std::int64_t nowNs,
                              std::int64_t holdNs) noexcept {
  hal::gpio::EdgeEvent edges[64];
  const std::uint64_t before = m_counters.pulses;
  // The wall clock of an edge: its kernel (monotonic) time, moved by the clocks' offset now.
  const std::int64_t wallOffsetNs = hal::gpio::wallClockNs() - monotonicNs();
  handEdges();
  for (;;) {
    const std::size_t n = line.read(edges);
    if (n == 0) break;
    for (std::size_t i = 0; i < n; ++i) accept(edges[i], wallOffsetNs, clock, history);
  }
  while (m_pendingCount > 0) {
    const Pending& p = m_pending[m_pendingHead];
    const bool waited = holdNs <= 0 || nowNs - p.kernelNs >= holdNs;
    const bool poseAfter = clock.fit().valid && history.size() > 0 &&
                           history.newestUs() >= clock.toDeviceUs(p.kernelNs);
    if (!waited && !poseAfter) break;
    if (!resolveOldest(clock, history)) break;  // the I/O queue is full: it waits
  }
  return static_cast<std::size_t>(m_counters.pulses - before);
}

void TriggerStage::flush(const hal::ClockMapper& clock, const core::PoseHistory& history) noexcept {
  // At shutdown the I/O thread still drains: give a full queue a second to make room.
  const std::int64_t deadline = monotonicNs() + 1'000'000'000;
  while (m_pendingCount > 0) {
    if (resolveOldest(clock, history)) continue;
    if (monotonicNs() > deadline) {
      m_counters.pulsesLost += m_pendingCount;
      m_pendingCount = 0;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace nasion::firmware
