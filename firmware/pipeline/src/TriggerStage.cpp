#include "nasion/firmware/TriggerStage.hpp"

namespace nasion::firmware {

std::size_t TriggerStage::run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                              const core::PoseHistory& history) noexcept {
  hal::gpio::EdgeEvent edges[64];
  std::size_t pulses = 0;
  for (;;) {
    const std::size_t n = line.read(edges);
    if (n == 0) break;
    for (std::size_t i = 0; i < n; ++i) {
      if (m_filter.process(edges[i]) != hal::gpio::EdgeVerdict::Pulse) continue;
      ++pulses;
      ++m_counters.pulses;
      const hal::gpio::PulsePose p = hal::gpio::poseAtPulse(
          m_filter.pulseSequence(), edges[i].kernelNs, clock, history, m_framePeriodUs);
      if (!p.valid) ++m_counters.invalidPoses;
      if (m_log != nullptr && !m_log->append(p))
        ++m_counters.logFailures;  // logged first: never lost
      if (m_publisher != nullptr) {
        comms::TriggerEventMsg m;
        m.seq = p.seq;
        m.kernelMonotonicNs = p.kernelNs;
        m.deviceTimeUs = p.deviceUs;
        m.poseValid = p.valid;
        m.poseAgeMs = static_cast<float>(p.ageMs);
        m.status = !p.valid ? comms::TrackingStatus::Lost
                   : p.kind == core::PoseQuery::Kind::Extrapolated
                       ? comms::TrackingStatus::Coasting
                       : comms::TrackingStatus::Tracking;
        m.ref_T_head = p.ref_T_head;
        if (m_publisher->publish(m).ok()) {
          ++m_counters.published;
        } else {
          ++m_counters.publishFailures;
        }
      }
    }
  }
  return pulses;
}

}  // namespace nasion::firmware
