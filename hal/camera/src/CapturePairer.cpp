#include "nasion/hal/camera/CapturePairer.hpp"

#include <algorithm>

namespace nasion::hal {

CapturePairer::CapturePairer(const PairingConfig& config)
    : m_config(config), m_tolerance(framePeriodUs(config.fps) / 2) {
  m_config.queueDepth = std::max<std::size_t>(1, config.queueDepth);
  for (Queue& q : m_q) q.items = std::make_unique<PooledCapture[]>(m_config.queueDepth);
}

PooledCapture& CapturePairer::front(int device) noexcept {
  Queue& q = m_q[device];
  return q.items[q.head];
}

void CapturePairer::dropFront(int device) noexcept {
  Queue& q = m_q[device];
  q.items[q.head] = PooledCapture{};  // gives the buffer back to its pool
  q.head = (q.head + 1) % m_config.queueDepth;
  --q.size;
  ++(device == 0 ? m_counters.unmatchedMaster : m_counters.unmatchedSubordinate);
}

void CapturePairer::push(int device, PooledCapture&& c) noexcept {
  Queue& q = m_q[device];
  const std::int64_t t = c.capture.deviceTimestampUs;
  const std::int64_t period = framePeriodUs(m_config.fps);
  if (q.haveLast) {
    if (t <= q.last) {
      ++(device == 0 ? m_counters.backwardsMaster : m_counters.backwardsSubordinate);
      return;  // out of order: cannot be paired in sequence; dropped (its buffer is released)
    }
    if (t - q.last > period + period / 2) {
      const auto missing = static_cast<std::uint64_t>((t - q.last + period / 2) / period - 1);
      (device == 0 ? m_counters.skippedMaster : m_counters.skippedSubordinate) += missing;
    }
  }
  q.haveLast = true;
  q.last = t;
  if (q.size == m_config.queueDepth) dropFront(device);  // its partner never came
  q.items[(q.head + q.size) % m_config.queueDepth] = std::move(c);
  ++q.size;
}

bool CapturePairer::pop(CapturePair& out) noexcept {
  while (m_q[0].size > 0 && m_q[1].size > 0) {
    const std::int64_t tm = front(0).capture.deviceTimestampUs;
    const std::int64_t ts = front(1).capture.deviceTimestampUs;
    const std::int64_t skew = ts - (tm + m_config.subordinateDelayUs);
    if (skew < -m_tolerance) {
      dropFront(1);  // the subordinate capture is older than any master capture still coming
    } else if (skew > m_tolerance) {
      dropFront(0);
    } else {
      out.master = std::move(front(0));
      out.subordinate = std::move(front(1));
      out.skewUs = skew;
      for (int d = 0; d < 2; ++d) {
        Queue& q = m_q[d];
        q.items[q.head] = PooledCapture{};
        q.head = (q.head + 1) % m_config.queueDepth;
        --q.size;
      }
      ++m_counters.pairs;
      return true;
    }
  }
  return false;
}

void CapturePairer::clear() noexcept {
  for (int d = 0; d < 2; ++d) {
    while (m_q[d].size > 0) dropFront(d);
    m_q[d].haveLast = false;
  }
}

}  // namespace nasion::hal
