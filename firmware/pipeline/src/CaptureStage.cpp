#include "nasion/firmware/CaptureStage.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "nasion/hal/camera/TriggerTrack.hpp"

namespace nasion::firmware {

void CaptureStage::run(const std::atomic<bool>& stop) noexcept {
  if (m_config.replay) {
    // A replay's file reading and copying stand in for a live device's USB transfers, which cost
    // the host little CPU; at the live capture priority they would preempt the tracker.
    const sched_param normal{};
    (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
  }
  hal::PooledCapture pc;
  hal::Capture last;  // edges after the last capture are mapped through it
  while (!stop.load()) {
    m_heartbeat.beat();
    const hal::ReadStatus st = m_source.next(pc);
    // Skipped and counted by the source; or nothing yet (a live device that timed out, or is
    // away and being reopened: its health says so to DeviceStatus).
    if (st == hal::ReadStatus::Corrupt || st == hal::ReadStatus::NotReady) continue;
    if (st == hal::ReadStatus::PoolExhausted) {
      m_drops.fetch_add(1);
      continue;
    }
    if (st != hal::ReadStatus::Ok) break;
    const std::int64_t t = pc.capture.deviceTimestampUs;
    const std::int64_t t0 = m_clock.anchor(t);
    if (pastDuration(t, t0)) break;
    if (m_config.replay && !m_config.fast) waitUntil(m_clock.laidNs(t), stop);
    pc.capture.hostTimestampNs = monotonicNs();
    forwardTriggers(pc.capture);
    if (m_record != nullptr) (void)m_record->offer(pc.capture);  // counted when it is behind
    last.deviceTimestampUs = pc.capture.deviceTimestampUs;
    last.hostTimestampNs = pc.capture.hostTimestampNs;
    handOver(pc, stop);
  }
  if (last.hostTimestampNs != 0) forwardTriggers(last);
  m_heartbeat.finish();
}

bool CaptureStage::pastDuration(std::int64_t deviceUs, std::int64_t t0) const noexcept {
  return m_config.durationS > 0 && static_cast<double>(deviceUs - t0) * 1e-6 > m_config.durationS;
}

void CaptureStage::waitUntil(std::int64_t dueNs, const std::atomic<bool>& stop) noexcept {
  for (std::int64_t now = monotonicNs(); !stop.load() && now < dueNs; now = monotonicNs()) {
    m_heartbeat.beat();  // waiting for the recorded time (a gap in the recording) is not a stall
    const timespec ts{0, std::min<long>(2'000'000, static_cast<long>(dueNs - now))};
    nanosleep(&ts, nullptr);
  }
}

void CaptureStage::forwardTriggers(const hal::Capture& c) noexcept {
  hal::DataEvent ev[8];
  std::size_t n = 0;
  while ((n = m_source.drainEvents(ev)) > 0) {
    for (std::size_t i = 0; i < n; ++i) {
      hal::TriggerRecord r;
      if (m_triggers == nullptr || !hal::decodeTrigger({ev[i].payload, ev[i].size}, r)) continue;
      m_triggers->inject(
          {m_clock.hostNs(ev[i].deviceTimestampUs, c.deviceTimestampUs, c.hostTimestampNs),
           r.edge == 1});
      m_edges.fetch_add(1);
    }
    if (n < std::size(ev)) break;
  }
}

void CaptureStage::handOver(hal::PooledCapture& pc, const std::atomic<bool>& stop) noexcept {
  if (!m_config.fast) {
    if (!m_out.tryPush(pc)) m_drops.fetch_add(1);  // the tracker is behind: latency wins
    return;
  }
  while (!stop.load() && !m_out.tryPush(pc)) {
    m_heartbeat.beat();  // waiting for the tracker is not a stall
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
}

}  // namespace nasion::firmware
