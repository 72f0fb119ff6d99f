// Every thread the appliance starts, in one table (ARCHITECTURE.md, section 6): name, priority
// (SCHED_FIFO when permitted, else the default policy), CPU (-1: any). Nothing else in nasion
// starts threads; Cyclone DDS's own threads are configured by its XML profile.
#pragma once

#include <array>
#include <functional>
#include <string_view>
#include <thread>

namespace nasion::firmware {

struct ThreadSpec {
  const char* name;  // at most 15 characters (pthread names)
  int priority;      // SCHED_FIFO priority, 0 = normal
  int cpu;           // -1: no affinity
};

enum class ThreadId : std::size_t {
  CaptureMaster,
  CaptureSubordinate,
  Track,
  Publish,
  Gpio,
  Usb,
  Count
};

inline constexpr std::array<ThreadSpec, static_cast<std::size_t>(ThreadId::Count)> kThreads = {{
    {"capture.master", 40, -1},
    {"capture.sub", 40, -1},
    {"track", 30, -1},
    {"publish", 20, -1},
    {"gpio", 50, -1},
    {"usb", 0, -1},
}};

constexpr bool validThreadTable() {
  for (const ThreadSpec& t : kThreads) {
    if (std::string_view(t.name).size() > 15 || t.priority < 0 || t.priority > 99) return false;
  }
  return true;
}
static_assert(validThreadTable(), "thread names <= 15 chars, priorities 0..99");

// Starts the thread of the table entry (names it; applies priority and CPU where permitted).
// `placement`, when given, replaces the table's priority and CPU: a board's assignment
// (board/<name>/Board.hpp lists the same threads in the same order).
std::thread startThread(ThreadId id, std::function<void()> body,
                        const ThreadSpec* placement = nullptr);

}  // namespace nasion::firmware
