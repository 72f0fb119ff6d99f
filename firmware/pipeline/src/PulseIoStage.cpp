#include "nasion/firmware/PulseIoStage.hpp"

#include <chrono>
#include <cmath>
#include <thread>

namespace nasion::firmware {

void PulseIoStage::run(const std::atomic<bool>& producerDone) noexcept {
  while (true) {
    m_heartbeat.beat();
    (void)takeCommands();
    if (drain() > 0) continue;
    if (producerDone.load() && m_in.size() == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  m_heartbeat.finish();
}

std::size_t PulseIoStage::drain() noexcept {
  std::size_t total = 0;
  for (;;) {
    std::size_t n = 0;
    while (n < kBatch && m_in.pop(m_batch[n])) ++n;
    if (n == 0) return total;
    total += n;
    // The log first (it is the record), flushed once for the batch; then the network.
    if (m_log != nullptr) {
      bool ok = true;
      for (std::size_t i = 0; i < n; ++i)
        ok = m_log->append(m_batch[i].kind, m_batch[i].pulse, m_batch[i].wallNs, false) && ok;
      if (m_beforeSync) m_beforeSync();
      ok = ok && m_log->sync();
      if (ok) {
        m_logged.fetch_add(n);
      } else {
        m_logFailures.fetch_add(n);
        m_failed.store(true);
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (m_batch[i].kind != hal::gpio::PulseLog::Record::Pose) continue;
      publish(m_batch[i].pulse);
      if (m_record != nullptr) {
        // The track's index counts from 0; the box's pulse seq from 1.
        const std::uint64_t seq = m_batch[i].pulse.seq;
        RecordedPulse r{static_cast<std::uint32_t>(seq > 0 ? seq - 1 : 0),
                        m_batch[i].pulse.deviceUs};
        (void)m_record->tryPush(r);  // full: the recorder is gone or far behind (it counts none)
      }
    }
    // Alive after each batch: a slow disk with pulses always queued keeps this loop busy, and
    // only a flush that itself hangs past the watchdog's stall time is a stall.
    m_heartbeat.beat();
  }
}

void PulseIoStage::publish(const hal::gpio::PulsePose& p) noexcept {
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
    m_published.fetch_add(1);
  } else {
    m_publishFailures.fetch_add(1);
  }
}

const char* commandProblem(const comms::CommandMsg& c) noexcept {
  if (c.kind != comms::CommandKind::Confirm) return nullptr;
  if (c.hasTarget) {
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(c.targetInHeadMm(i)) || std::abs(c.targetInHeadMm(i)) > 500)
        return "target_in_head_mm outside [-500, 500] mm";
    }
  }
  if (c.hasLimits) {
    // gpio.interlock.max_motion_mm / _deg's ranges (NaN fails both comparisons).
    if (!(c.maxMotionMm >= 0.1 && c.maxMotionMm <= 50)) return "max_motion_mm outside [0.1, 50]";
    if (!(c.maxMotionDeg >= 0.1 && c.maxMotionDeg <= 45)) return "max_motion_deg outside [0.1, 45]";
  }
  return nullptr;
}

std::size_t PulseIoStage::takeCommands() noexcept {
  if (m_publisher == nullptr) return 0;
  std::size_t accepted = 0;
  for (std::size_t n; (n = m_publisher->takeCommands(m_received)) > 0;) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!m_policy.accept || commandProblem(m_received[i]) != nullptr ||
          !m_commands.tryPush(m_received[i])) {
        m_commandsRefused.fetch_add(1);
        continue;
      }
      m_commandsAccepted.fetch_add(1);
      ++accepted;
    }
  }
  return accepted;
}

PulseIoCounters PulseIoStage::counters() const noexcept {
  return {m_logged.load(),          m_logFailures.load(),      m_published.load(),
          m_publishFailures.load(), m_commandsAccepted.load(), m_commandsRefused.load()};
}

}  // namespace nasion::firmware
