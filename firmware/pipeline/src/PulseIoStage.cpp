#include "nasion/firmware/PulseIoStage.hpp"

#include <chrono>
#include <thread>

namespace nasion::firmware {

void PulseIoStage::run(const std::atomic<bool>& producerDone) noexcept {
  while (true) {
    m_heartbeat.beat();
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
    for (std::size_t i = 0; i < n; ++i)
      if (m_batch[i].kind == hal::gpio::PulseLog::Record::Pose) publish(m_batch[i].pulse);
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

PulseIoCounters PulseIoStage::counters() const noexcept {
  return {m_logged.load(), m_logFailures.load(), m_published.load(), m_publishFailures.load()};
}

}  // namespace nasion::firmware
