#include "nasion/firmware/Watchdog.hpp"

namespace nasion::firmware {

bool Watchdog::watch(const Heartbeat& heartbeat, const char* reason) noexcept {
  if (m_count == m_entries.size()) return false;
  m_entries[m_count++] = {&heartbeat, reason, heartbeat.beats(), 0};
  return true;
}

void Watchdog::start(std::int64_t nowNs) noexcept {
  for (std::size_t i = 0; i < m_count; ++i) {
    m_entries[i].beats = m_entries[i].heartbeat->beats();
    m_entries[i].changedNs = nowNs;
  }
}

const char* Watchdog::check(std::int64_t nowNs) noexcept {
  for (std::size_t i = 0; i < m_count; ++i) {
    Entry& e = m_entries[i];
    if (e.heartbeat->finished()) continue;
    const std::uint64_t beats = e.heartbeat->beats();
    if (beats != e.beats) {
      e.beats = beats;
      e.changedNs = nowNs;
    } else if (nowNs - e.changedNs > m_stallNs) {
      return e.reason;
    }
  }
  return nullptr;
}

}  // namespace nasion::firmware
