#include "nasion/hal/gpio/Trigger.hpp"

namespace nasion::hal::gpio {

EdgeVerdict TriggerFilter::process(const EdgeEvent& e) noexcept {
  // Storm detection counts every edge in fixed windows; it ends after a quiet window.
  if (e.kernelNs - m_windowStartNs >= m_c.stormWindowNs) {
    const double seconds = static_cast<double>(e.kernelNs - m_windowStartNs) / 1e9;
    const double rate = seconds > 0 ? static_cast<double>(m_windowEdges) / seconds : 0.0;
    const bool wasStorming = m_storming;
    // The window that just closed decides; a long gap means the rate dropped.
    m_storming = rate > m_c.stormRateHz && e.kernelNs - m_windowStartNs < 2 * m_c.stormWindowNs;
    if (m_storming && !wasStorming) ++m_counters.storms;
    m_windowStartNs = e.kernelNs;
    m_windowEdges = 0;
  }
  ++m_windowEdges;
  if (!m_storming && static_cast<double>(m_windowEdges) >
                         m_c.stormRateHz * static_cast<double>(m_c.stormWindowNs) / 1e9) {
    m_storming = true;  // the current window is already over the limit
    ++m_counters.storms;
  }
  if (m_storming) {
    ++m_counters.stormEdges;
    return EdgeVerdict::Storm;
  }
  const bool wanted = m_c.edge == Edge::Both || (m_c.edge == Edge::Rising) == e.rising;
  if (!wanted) {
    ++m_counters.wrongEdge;
    return EdgeVerdict::WrongEdge;
  }
  if (m_havePulse && e.kernelNs - m_lastPulseNs < m_c.debounceNs) {
    ++m_counters.bounces;
    return EdgeVerdict::Bounce;
  }
  m_havePulse = true;
  m_lastPulseNs = e.kernelNs;
  ++m_counters.pulses;
  return EdgeVerdict::Pulse;
}

}  // namespace nasion::hal::gpio
