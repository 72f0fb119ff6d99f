// The watchdog: every thread's heartbeat, sampled by the supervising (main) thread. A thread
// whose heartbeat has not moved for stallNs, and that has not finished, is stalled. Fixed
// capacity, no allocation. It is also what tells systemd the service lives: WATCHDOG=1 goes out
// only while every stage beats (not on poses: a box without poses, a camera unplugged or a long
// acquisition, is alive), so systemd's WatchdogSec (board/common/nasion.service: 6 s, three times
// watchdog.stall_s) acts only when this watchdog itself cannot.
#pragma once

#include <array>
#include <cstdint>

#include "nasion/firmware/Stage.hpp"

namespace nasion::firmware {

class Watchdog {
 public:
  static constexpr std::size_t kMaxWatched = 8;

  explicit Watchdog(std::int64_t stallNs) : m_stallNs(stallNs) {}
  // `reason` is what the fault says ("track stage stalled"), a string that outlives the watchdog.
  bool watch(const Heartbeat& heartbeat, const char* reason) noexcept;
  // Starts every clock from now (the threads have just started).
  void start(std::int64_t nowNs) noexcept;
  // The reason of the first stalled thread, or nullptr.
  const char* check(std::int64_t nowNs) noexcept;
  std::size_t watched() const noexcept { return m_count; }
  // After a check() that found no stall: WATCHDOG=1 to systemd, at most once per intervalNs.
  // Returns whether it was sent.
  bool notifyAlive(std::int64_t nowNs, std::int64_t intervalNs = 1'000'000'000) noexcept;

 private:
  struct Entry {
    const Heartbeat* heartbeat = nullptr;
    const char* reason = "";
    std::uint64_t beats = 0;
    std::int64_t changedNs = 0;
  };
  std::int64_t m_stallNs;
  std::array<Entry, kMaxWatched> m_entries{};
  std::size_t m_count = 0;
  std::int64_t m_notifiedNs = 0;
  bool m_notified = false;
};

// systemd's notification protocol (sd_notify without libsystemd): a datagram to $NOTIFY_SOCKET.
// Returns whether it was sent (false without $NOTIFY_SOCKET).
bool sdNotify(const char* message) noexcept;

}  // namespace nasion::firmware
