#include "nasion/firmware/LoopingSource.hpp"

#include <algorithm>

namespace nasion::firmware {

namespace {
void shift(hal::Capture& c, std::int64_t us) noexcept {
  c.deviceTimestampUs += us;
  for (hal::ImageView* v : {&c.color, &c.depth, &c.ir})
    if (v->present()) v->deviceTimestampUs += us;
}
}  // namespace

hal::ReadStatus LoopingSource::next(hal::PooledCapture& out) noexcept {
  hal::ReadStatus s = m_inner->next(out);
  if (s == hal::ReadStatus::EndOfStream && m_firstUs >= 0) {
    if (!rewind()) return s;
    s = m_inner->next(out);
  }
  if (s != hal::ReadStatus::Ok) return s;
  if (m_loops == 0) {
    if (m_firstUs < 0) m_firstUs = out.capture.deviceTimestampUs;
    m_lastUs = std::max(m_lastUs, out.capture.deviceTimestampUs);
  }
  if (m_offsetUs != 0) shift(out.capture, m_offsetUs);
  return s;
}

bool LoopingSource::rewind() noexcept {
  if (m_firstUs < 0) return false;
  // What the ending pass still holds keeps that pass's times.
  while (m_pendingCount < kPending) {
    const std::size_t n =
        m_inner->drainEvents(std::span(m_pending + m_pendingCount, kPending - m_pendingCount));
    if (n == 0) break;
    for (std::size_t i = m_pendingCount; i < m_pendingCount + n; ++i)
      m_pending[i].deviceTimestampUs += m_offsetUs;
    m_pendingCount += n;
  }
  if (!m_inner->rewind()) return false;
  // The first device to end sets the period: its span and one frame period, in whole frames.
  const std::int64_t frameUs = hal::framePeriodUs(m_inner->info().config.fps);
  std::int64_t period = m_period.us.load();
  if (period == 0) {
    // Its span in whole frame periods and two more: the next pass starts one spare frame after
    // this one's last, and the other device, whose recording may hold one capture more, fits
    // the same period (a frame longer would make the pair's skew grow by a frame each pass).
    const std::int64_t frame = std::max<std::int64_t>(frameUs, 1);
    const std::int64_t span = m_lastUs - m_firstUs;
    const std::int64_t rounded = (span + frame - 1) / frame * frame + 2 * frame;
    m_period.us.compare_exchange_strong(period, rounded);
    period = m_period.us.load();
  }
  while (m_firstUs + period <= m_lastUs) period += std::max<std::int64_t>(frameUs, 1);
  m_offsetUs += period;
  ++m_loops;
  return true;
}

std::size_t LoopingSource::drainEvents(std::span<hal::DataEvent> out) noexcept {
  std::size_t k = 0;
  for (; k < m_pendingCount && k < out.size(); ++k) out[k] = m_pending[k];
  if (k > 0) {
    std::copy(m_pending + k, m_pending + m_pendingCount, m_pending);
    m_pendingCount -= k;
    if (m_pendingCount > 0) return k;
  }
  const std::size_t n = m_inner->drainEvents(out.subspan(k));
  for (std::size_t i = k; i < k + n; ++i) out[i].deviceTimestampUs += m_offsetUs;
  return k + n;
}

}  // namespace nasion::firmware
