#include "nasion/firmware/SyncOutput.hpp"

#include <time.h>

#include <algorithm>

#include "nasion/firmware/Threads.hpp"

namespace nasion::firmware {

namespace {
std::int64_t nowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
void sleepUntil(std::int64_t tNs) {
  timespec ts{static_cast<time_t>(tNs / 1'000'000'000), static_cast<long>(tNs % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}
}  // namespace

void SyncOutput::start() {
  if (m_run.exchange(true)) return;
  m_train.t0Ns = nowNs() + 1'000'000;  // first pulse 1 ms from now
  m_thread = startThread(ThreadId::SyncOut, m_board, [this] { loop(); });
}

void SyncOutput::stop() {
  if (!m_run.exchange(false)) return;
  if (m_thread.joinable()) m_thread.join();
  (void)m_line.set(false);
}

void SyncOutput::loop() {
  std::int64_t edge = m_train.t0Ns;
  bool high = false;
  while (m_run.load()) {
    sleepUntil(edge);
    const std::int64_t late = nowNs() - edge;
    if (late > m_worstLateNs.load()) m_worstLateNs.store(late);
    high = !high;
    (void)m_line.set(high);
    edge = m_train.nextEdgeAfter(edge);
    if (high) {
      m_pulses.fetch_add(1);
      // Rising edges keep the absolute schedule; a late rise still gets its full width, so the
      // Kinect never sees a pulse shorter than widthNs (it needs more than 8 us).
      edge = std::max(edge, nowNs() + m_train.widthNs);
    }
  }
  if (high) sleepUntil(edge);  // stopping mid-pulse still gives the pulse its full width
  (void)m_line.set(false);
}

}  // namespace nasion::firmware
