#include "nasion/firmware/StateMachine.hpp"

#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::firmware {

bool StateMachine::moveTo(PipelineState s) noexcept {
  if (s == state()) return false;
  m_state.store(s);
  ++m_transitions;
  return true;
}

bool StateMachine::fault(const char* reason) noexcept {
  if (state() == PipelineState::Fault) return false;  // the first reason stands
  m_reason = reason;
  return moveTo(PipelineState::Fault);
}

void StateMachine::requestFault(const char* reason) noexcept {
  const char* none = nullptr;
  (void)m_requested.compare_exchange_strong(none, reason);
}

bool StateMachine::applyRequests() noexcept {
  const char* r = m_requested.load();
  return r != nullptr && fault(r);
}

bool StateMachine::onFrame(const FrameOutcome& f) noexcept {
  const PipelineState s = state();
  if (s == PipelineState::Fault || s == PipelineState::Boot || s == PipelineState::Discover)
    return false;
  if (f.hostNs != 0) m_lastFrameNs = f.hostNs;
  if (f.calibrationSuspect) {
    if (f.valid) {
      m_haveGood = true;
      m_lastGoodUs = f.tUs;
      m_lastGoodNs = f.hostNs;
    }
    const bool newReason = m_reason != kCalibrationSuspectReason;
    m_reason = kCalibrationSuspectReason;
    return moveTo(PipelineState::Degraded) || newReason;
  }
  if (f.valid) {
    m_haveGood = true;
    m_lastGoodUs = f.tUs;
    m_lastGoodNs = f.hostNs;
    const bool wasSuspect = m_reason == kCalibrationSuspectReason;  // its end is news too
    const char* reason = "";
    if (f.degraded & track::kDepthOutOfRange)
      reason = kDepthOutOfRangeReason;
    else if (f.degraded)
      reason = "a camera or a modality is missing or unusable";
    const bool newReason = f.degraded && reason != m_reason;
    m_reason = reason;
    return moveTo(f.degraded ? PipelineState::Degraded : PipelineState::Tracking) || wasSuspect ||
           newReason;
  }
  const bool wasTracking =
      s == PipelineState::Tracking || s == PipelineState::Degraded || s == PipelineState::Coasting;
  if (wasTracking && m_haveGood &&
      static_cast<double>(f.tUs - m_lastGoodUs) * 1e-6 <= m_config.maxCoastS) {
    m_reason = "brief loss: predicted pose";
    return moveTo(PipelineState::Coasting);
  }
  if (s == PipelineState::Acquire) return false;
  const char* lost = (f.degraded & track::kDepthOutOfRange) ? kDepthOutOfRangeReason : "face lost";
  const bool newReason = s == PipelineState::Lost && lost != m_reason;
  m_reason = lost;
  return moveTo(PipelineState::Lost) || newReason;
}

bool StateMachine::onIdle(std::int64_t nowNs) noexcept {
  const PipelineState s = state();
  if (s == PipelineState::Fault || s == PipelineState::Boot || s == PipelineState::Discover)
    return false;
  if (m_lastFrameNs == 0) {
    m_lastFrameNs = nowNs;  // the clock of "no frames" starts at the first idle pass
    return false;
  }
  const double silentS = static_cast<double>(nowNs - m_lastFrameNs) * 1e-9;
  if (m_config.noFramesFaultS > 0 && silentS > m_config.noFramesFaultS) {
    m_reason = "no frames from the cameras";
    return moveTo(PipelineState::Fault);
  }
  if ((s == PipelineState::Tracking || s == PipelineState::Degraded) &&
      silentS > 2 * m_config.framePeriodS) {
    m_reason = "no frames: predicted pose";
    return moveTo(PipelineState::Coasting);
  }
  if (s == PipelineState::Coasting && m_lastGoodNs != 0 &&
      static_cast<double>(nowNs - m_lastGoodNs) * 1e-9 > m_config.maxCoastS) {
    m_reason = "no frames";
    return moveTo(PipelineState::Lost);
  }
  return false;
}

}  // namespace nasion::firmware
