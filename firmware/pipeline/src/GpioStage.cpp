#include "nasion/firmware/GpioStage.hpp"

#include <poll.h>

#include "nasion/firmware/FailSafe.hpp"

#include <chrono>
#include <thread>

namespace nasion::firmware {

hal::gpio::LedState ledFor(PipelineState s) noexcept {
  switch (s) {
    case PipelineState::Tracking:
      return hal::gpio::LedState::Tracking;
    case PipelineState::Degraded:
    case PipelineState::Coasting:
      return hal::gpio::LedState::Degraded;
    case PipelineState::Fault:
      return hal::gpio::LedState::Fault;
    default:
      return hal::gpio::LedState::Lost;
  }
}

GpioStage::GpioStage(GpioQueue& in, TriggerStage& triggers, const GpioLines& lines,
                     const GpioStageConfig& config, PulseIoStage* io)
    : m_in(in),
      m_triggers(triggers),
      m_lines(lines),
      m_config(config),
      m_interlock(config.interlock),
      m_io(io) {}

void GpioStage::fault(const char* reason) noexcept {
  const char* none = nullptr;
  (void)m_faultReason.compare_exchange_strong(none, reason);
}

void GpioStage::readConfirm() noexcept {
  if (m_lines.confirm == nullptr) return;
  hal::gpio::EdgeEvent edges[16];
  constexpr std::int64_t kDebounceNs = 20'000'000;  // a pedal's contacts bounce for a few ms
  for (std::size_t n; (n = m_lines.confirm->read(edges)) > 0;) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!edges[i].rising || edges[i].kernelNs - m_lastConfirmNs < kDebounceNs) continue;
      m_lastConfirmNs = edges[i].kernelNs;
      confirm(edges[i].kernelNs, hal::gpio::PulseLog::Record::Confirm);
    }
  }
}

void GpioStage::confirm(std::int64_t atNs, hal::gpio::PulseLog::Record kind) noexcept {
  m_confirms.fetch_add(1);
  m_triggers.logConfirm(atNs, kind);
  // On target with the head where it is now; only with a valid pose (else it stays low, counted:
  // the summary and the log say so, and the operator confirms again once TRACKING).
  if (m_config.targetCheck == TargetCheck::Operator && !m_interlock.targetCheck())
    m_confirmsWithoutPose.fetch_add(1);
}

void GpioStage::readCommands(std::int64_t nowNs) noexcept {
  if (m_io == nullptr) return;
  comms::CommandMsg c;
  while (m_io->commands().pop(c)) {
    if (c.kind == comms::CommandKind::Release) {
      m_releases.fetch_add(1);
      m_triggers.logConfirm(nowNs, hal::gpio::PulseLog::Record::CommandRelease);
      m_interlock.release();
      continue;
    }
    if (c.hasTarget) m_interlock.setTarget(c.targetInHeadMm);
    if (c.hasLimits) m_interlock.setMotionLimits(c.maxMotionMm, c.maxMotionDeg);
    confirm(nowNs, hal::gpio::PulseLog::Record::CommandConfirm);
  }
}

void GpioStage::checkFaults() noexcept {
  if (const char* r = m_triggers.fault()) fault(r);
  if (m_io != nullptr && m_io->failed()) fault("the pulse log cannot be written");
  if (failsafe::tripped()) fault(kSignalled);
}

void GpioStage::run(const std::atomic<bool>& producerDone) noexcept {
  m_lastNs = monotonicNs();
  pollfd pfd{m_lines.trigger ? m_lines.trigger->fd() : -1, POLLIN, 0};
  while (true) {
    m_heartbeat.beat();
    step(monotonicNs());
    if (producerDone.load() && m_in.size() == 0) break;
    if (pfd.fd >= 0) {
      (void)::poll(&pfd, 1, 1);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  finish();
  m_heartbeat.finish();
}

void GpioStage::takePoses() noexcept {
  GpioPose g;
  while (m_in.pop(g)) {
    if (!g.statusOnly) m_clock.add(g.deviceUs, g.hostNs);
    m_history.add(g.deviceUs, g.pose, g.valid);
    // Only a fully tracked pose may hold the line high: DEGRADED (a camera or the landmarks
    // missing) and COASTING poses are for display, not for stimulating.
    m_interlock.onPose(g.captureNs, g.pose, g.valid && g.state == PipelineState::Tracking);
    m_state = g.state;
    if (m_state == PipelineState::Lost || m_state == PipelineState::Acquire) m_checked = false;
    if (m_config.targetCheck == TargetCheck::OnTracking && !m_checked && g.valid &&
        m_state == PipelineState::Tracking)
      m_checked = m_interlock.targetCheck();
  }
}

void GpioStage::checkCameras() noexcept {
  for (const hal::CaptureSource* c : m_cameras) {
    if (c == nullptr) continue;
    const hal::SourceHealth h = c->health();
    if (!h.connected) m_interlock.cameraLost(h.lostAtNs);
  }
}

void GpioStage::drive(std::int64_t nowNs) noexcept {
  if (m_lines.interlock) {
    const bool before = m_lines.interlock->level();
    m_interlock.apply(*m_lines.interlock, nowNs);
    if (before) m_highNs.fetch_add(nowNs - m_lastNs);
    if (!before && m_lines.interlock->level()) m_rises.fetch_add(1);
  }
  if (m_lines.led) (void)m_lines.led->set(hal::gpio::ledLevel(ledFor(m_state), nowNs));
  if (m_lines.heartbeat) {
    // Stops on a fault: the relay drops the interlock in hardware as well.
    if (faultReason() != nullptr) {
      if (m_heartbeatLevel) (void)m_lines.heartbeat->set(false);
      m_heartbeatLevel = false;
    } else if (nowNs - m_lastToggleNs >= m_config.heartbeatHalfPeriodNs) {
      m_heartbeatLevel = !m_heartbeatLevel;
      (void)m_lines.heartbeat->set(m_heartbeatLevel);
      m_lastToggleNs = nowNs;
    }
  }
  m_lastNs = nowNs;
}

void GpioStage::step(std::int64_t nowNs) noexcept {
  takePoses();
  checkCameras();
  readConfirm();
  readCommands(nowNs);
  if (m_lines.trigger) m_triggers.run(*m_lines.trigger, m_clock, m_history, nowNs, m_config.holdNs);
  checkFaults();
  if (faultReason() != nullptr) {
    m_interlock.fault();
    m_state = PipelineState::Fault;
  }
  drive(nowNs);
}

void GpioStage::finish() noexcept {
  // No pulse is dropped, even at shutdown: the edges still on the line, then every waiting pulse.
  if (m_lines.trigger) m_triggers.run(*m_lines.trigger, m_clock, m_history, monotonicNs(), 0);
  m_triggers.flush(m_clock, m_history);
  if (m_lines.interlock) (void)m_lines.interlock->set(false);
  if (m_lines.led) (void)m_lines.led->set(false);
  if (m_lines.heartbeat) (void)m_lines.heartbeat->set(false);
}

GpioStageCounters GpioStage::counters() const noexcept {
  return {m_rises.load(), static_cast<double>(m_highNs.load()) * 1e-9, m_confirms.load(),
          m_confirmsWithoutPose.load(), m_releases.load()};
}

}  // namespace nasion::firmware
