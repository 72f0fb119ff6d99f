#include "nasion/firmware/Watchdog.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>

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

bool Watchdog::notifyAlive(std::int64_t nowNs, std::int64_t intervalNs) noexcept {
  if (m_notified && nowNs - m_notifiedNs < intervalNs) return false;
  m_notified = true;
  m_notifiedNs = nowNs;
  return sdNotify("WATCHDOG=1");
}

bool sdNotify(const char* message) noexcept {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (path == nullptr || path[0] == '\0') return false;
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path, sizeof addr.sun_path - 1);
  const std::size_t pathLen = std::strlen(addr.sun_path);
  // An abstract name ('@' for the leading NUL) is exactly its bytes: no trailing NULs count.
  const bool abstract = addr.sun_path[0] == '@';
  if (abstract) addr.sun_path[0] = '\0';
  const auto addrLen =
      static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + pathLen + (abstract ? 0 : 1));
  const std::size_t n = std::strlen(message);
  const bool sent = ::sendto(fd, message, n, 0, reinterpret_cast<sockaddr*>(&addr), addrLen) ==
                    static_cast<ssize_t>(n);
  ::close(fd);
  return sent;
}

}  // namespace nasion::firmware
