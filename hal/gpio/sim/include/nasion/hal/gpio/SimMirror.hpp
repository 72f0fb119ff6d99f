// The simulated lines' outputs seen from another process: a small shared file (mmap) holding, per
// output line, its level, its write count and the CLOCK_MONOTONIC time of its last change. It is
// how a test watches the INTERLOCK and HEARTBEAT lines of a `nasion run` process it then kills
// (SIGKILL, SIGSEGV): what a retriggerable relay on the heartbeat line would see, and what the
// interlock line holds after the process is gone. The writer side is async-signal-safe (lock-free
// atomics and clock_gettime only), as OutputLine::set must be: the fail-safe handler calls it.
// A process opts in with NASION_GPIO_SIM_MIRROR=PATH (the sim backend only).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal::gpio {

struct SimMirrorSlot {
  char name[32];                     // NUL-terminated line name
  std::atomic<std::uint32_t> level;  // 0 low, 1 high
  std::uint32_t reserved;
  std::atomic<std::uint64_t> writes;    // every set() call
  std::atomic<std::uint64_t> changes;   // level changes
  std::atomic<std::int64_t> changedNs;  // CLOCK_MONOTONIC of the last change, 0 never
};
static_assert(std::atomic<std::uint64_t>::is_always_lock_free &&
                  std::atomic<std::uint32_t>::is_always_lock_free,
              "the mirror is shared between processes: its atomics must be address-free");

struct SimMirrorHeader {
  char magic[8];  // "NGPIOSM1"
  std::uint32_t slots;
  std::uint32_t reserved;
};

inline constexpr const char* kSimMirrorEnv = "NASION_GPIO_SIM_MIRROR";
inline constexpr std::uint32_t kSimMirrorMaxSlots = 16;

// A mapping of a mirror file: created (writer: one slot per line name, all low) or opened
// (reader, another process). Unmapped on destruction; the file stays.
class SimMirror {
 public:
  static core::Expected<SimMirror> create(const std::string& path,
                                          const std::vector<std::string>& lines);
  static core::Expected<SimMirror> open(const std::string& path);
  SimMirror(SimMirror&& o) noexcept;
  SimMirror& operator=(SimMirror&& o) noexcept;
  SimMirror(const SimMirror&) = delete;
  SimMirror& operator=(const SimMirror&) = delete;
  ~SimMirror();

  SimMirrorSlot* slot(const std::string& line) const noexcept;  // nullptr: no such line

  // The writer's update of one line (async-signal-safe).
  static void record(SimMirrorSlot& s, bool high) noexcept;

 private:
  SimMirror(void* base, std::size_t size) : m_base(base), m_size(size) {}
  void* m_base = nullptr;
  std::size_t m_size = 0;
};

// CLOCK_MONOTONIC in ns (async-signal-safe).
std::int64_t monotonicNs() noexcept;

}  // namespace nasion::hal::gpio
