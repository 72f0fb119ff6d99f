#include "nasion/firmware/TriggerStage.hpp"

namespace nasion::firmware {

std::size_t TriggerStage::run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                              const core::PoseHistory& history, std::int64_t nowNs,
                              std::int64_t holdNs) noexcept {
  hal::gpio::EdgeEvent edges[64];
  std::size_t pulses = 0;
  for (;;) {
    const std::size_t n = line.read(edges);
    if (n == 0) break;
    for (std::size_t i = 0; i < n; ++i) {
      if (m_filter.process(edges[i]) != hal::gpio::EdgeVerdict::Pulse) continue;
      ++pulses;
      ++m_counters.pulses;
      if (m_pendingCount == kMaxPending) {  // full: the oldest cannot wait any longer
        resolve(m_pending[m_pendingHead], clock, history);
        m_pendingHead = (m_pendingHead + 1) % kMaxPending;
        --m_pendingCount;
      }
      m_pending[(m_pendingHead + m_pendingCount) % kMaxPending] = {m_filter.pulseSequence(),
                                                                   edges[i].kernelNs};
      ++m_pendingCount;
    }
  }
  while (m_pendingCount > 0) {
    const Pending& p = m_pending[m_pendingHead];
    const bool waited = holdNs <= 0 || nowNs - p.kernelNs >= holdNs;
    const bool poseAfter = clock.fit().valid && history.size() > 0 &&
                           history.newestUs() >= clock.toDeviceUs(p.kernelNs);
    if (!waited && !poseAfter) break;
    resolve(p, clock, history);
    m_pendingHead = (m_pendingHead + 1) % kMaxPending;
    --m_pendingCount;
  }
  return pulses;
}

void TriggerStage::flush(const hal::ClockMapper& clock, const core::PoseHistory& history) noexcept {
  while (m_pendingCount > 0) {
    resolve(m_pending[m_pendingHead], clock, history);
    m_pendingHead = (m_pendingHead + 1) % kMaxPending;
    --m_pendingCount;
  }
}

void TriggerStage::resolve(const Pending& pending, const hal::ClockMapper& clock,
                           const core::PoseHistory& history) noexcept {
  const hal::gpio::PulsePose p =
      hal::gpio::poseAtPulse(pending.seq, pending.kernelNs, clock, history, m_framePeriodUs);
  if (!p.valid) ++m_counters.invalidPoses;
  if (m_log != nullptr && !m_log->append(p)) ++m_counters.logFailures;  // logged first
  if (m_publisher == nullptr) return;
  comms::TriggerEventMsg m;
  m.seq = p.seq;
  m.kernelMonotonicNs = p.kernelNs;
  m.deviceTimeUs = p.deviceUs;
  m.poseValid = p.valid;
  m.poseAgeMs = static_cast<float>(p.ageMs);
  m.status = !p.valid                                        ? comms::TrackingStatus::Lost
             : p.kind == core::PoseQuery::Kind::Extrapolated ? comms::TrackingStatus::Coasting
                                                             : comms::TrackingStatus::Tracking;
  m.ref_T_head = p.ref_T_head;
  if (m_publisher->publish(m).ok()) {
    ++m_counters.published;
  } else {
    ++m_counters.publishFailures;
  }
}

}  // namespace nasion::firmware
