#include "nasion/firmware/StateMachine.hpp"

namespace nasion::firmware {

bool StateMachine::moveTo(PipelineState s) noexcept {
  if (s == m_state) return false;
  m_state = s;
  ++m_transitions;
  return true;
}

bool StateMachine::fault(const char* reason) noexcept {
  m_reason = reason;
  return moveTo(PipelineState::Fault);
}

bool StateMachine::onFrame(const FrameOutcome& f) noexcept {
  if (m_state == PipelineState::Fault || m_state == PipelineState::Boot ||
      m_state == PipelineState::Discover)
    return false;
  if (f.valid) {
    m_haveGood = true;
    m_lastGoodUs = f.tUs;
    m_reason = f.degraded ? "a camera or a modality is missing or unusable" : "";
    return moveTo(f.degraded ? PipelineState::Degraded : PipelineState::Tracking);
  }
  const bool wasTracking = m_state == PipelineState::Tracking ||
                           m_state == PipelineState::Degraded || m_state == PipelineState::Coasting;
  if (wasTracking && m_haveGood &&
      static_cast<double>(f.tUs - m_lastGoodUs) * 1e-6 <= m_config.maxCoastS) {
    m_reason = "brief loss: predicted pose";
    return moveTo(PipelineState::Coasting);
  }
  if (m_state == PipelineState::Acquire) return false;
  m_reason = "face lost";
  return moveTo(PipelineState::Lost);
}

}  // namespace nasion::firmware
