#include "nasion/hal/gpio/Interlock.hpp"

#include <cmath>

namespace nasion::hal::gpio {

const char* toString(InterlockReason r) noexcept {
  switch (r) {
    case InterlockReason::Ok:
      return "ok";
    case InterlockReason::NoTargetCheck:
      return "no target check";
    case InterlockReason::PoseInvalid:
      return "pose invalid";
    case InterlockReason::PoseStale:
      return "pose stale";
    case InterlockReason::CameraLost:
      return "a camera is lost";
    case InterlockReason::Moved:
      return "head moved since the target check";
    case InterlockReason::Fault:
      return "fault";
  }
  return "?";
}

void Interlock::onPose(std::int64_t captureNs, const core::Se3& ref_T_head, bool valid) noexcept {
  if (captureNs < m_newestNs) return;
  m_newestNs = captureNs;
  m_valid = valid;
  if (!valid) return;
  if (m_cameraLost && captureNs > m_lostAtNs) m_cameraLost = false;  // captured since the return
  m_lastValidNs = captureNs;
  m_current = ref_T_head;
  if (m_haveCheck) {
    // Motion of the target point and of the head's orientation, since the check.
    const core::Vec3 now = ref_T_head * m_c.targetInHeadMm;
    const core::Vec3 then = m_atCheck * m_c.targetInHeadMm;
    m_motionMm = (now - then).norm();
    m_motionDeg = core::logSo3(ref_T_head.rotation() * m_atCheck.rotation().conjugate()).norm() *
                  180.0 / M_PI;
    // Moved past a limit: the check is spent; only a new confirmation raises the line again,
    // even if the head comes back.
    if (m_motionMm > m_c.maxMotionMm || m_motionDeg > m_c.maxMotionDeg) m_movedAway = true;
  }
}

bool Interlock::targetCheck() noexcept {
  m_atCheck = m_current;
  m_haveCheck = m_valid;
  m_movedAway = false;
  m_motionMm = m_motionDeg = 0;
  return m_haveCheck;
}

InterlockReason Interlock::reason(std::int64_t nowNs) const noexcept {
  if (m_fault) return InterlockReason::Fault;
  if (!m_valid) return InterlockReason::PoseInvalid;
  if (m_cameraLost) return InterlockReason::CameraLost;
  if (nowNs - m_lastValidNs > m_c.maxPoseAgeNs) return InterlockReason::PoseStale;
  if (!m_haveCheck) return InterlockReason::NoTargetCheck;
  if (m_movedAway) return InterlockReason::Moved;
  return InterlockReason::Ok;
}

bool Interlock::apply(OutputLine& line, std::int64_t nowNs) noexcept {
  const bool high = allowed(nowNs);
  if (!line.set(high)) {
    m_fault = true;  // cannot drive the line: try to force it low and stay in fault
    (void)line.set(false);
    return false;
  }
  return true;
}

bool ledLevel(LedState s, std::int64_t nowNs) noexcept {
  const std::int64_t ms = (nowNs / 1'000'000) % 1000;
  switch (s) {
    case LedState::Tracking:
      return true;
    case LedState::Degraded:
      return ms < 500;
    case LedState::Lost:
      return ms % 250 < 125;
    case LedState::Fault:
      return ms < 100 || (ms >= 200 && ms < 300);
  }
  return false;
}

bool SyncPulseTrain::levelAt(std::int64_t tNs) const noexcept {
  std::int64_t phase = (tNs - t0Ns) % periodNs;
  if (phase < 0) phase += periodNs;
  return phase < widthNs;
}

std::int64_t SyncPulseTrain::nextEdgeAfter(std::int64_t tNs) const noexcept {
  std::int64_t phase = (tNs - t0Ns) % periodNs;
  if (phase < 0) phase += periodNs;
  const std::int64_t start = tNs - phase;
  return phase < widthNs ? start + widthNs : start + periodNs;
}

}  // namespace nasion::hal::gpio
