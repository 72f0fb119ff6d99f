// The facts of one box: GPIO chip and line names, the CPU assignment of each pipeline thread,
// the DDS profile. Data only: constexpr tables, checked at compile time by validate().
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

namespace nasion::board {

struct CpuAssignment {
  std::string_view thread;  // a name from firmware's thread table
  int cpu;                  // -1: not pinned
  int priority;             // SCHED_FIFO priority, 0: SCHED_OTHER
};

struct BoardSpec {
  std::string_view name;
  std::string_view description;
  int cpuCount;
  // GPIO (libgpiod chip lookup: name, number, label or path).
  std::string_view gpioChip;
  std::string_view triggerLine;    // TMS trigger input (from the stimulator's trigger out)
  std::string_view interlockLine;  // output, high = pulses allowed
  std::string_view ledLine;        // status LED
  std::string_view syncLine;       // optional 30 Hz sync out to the master's Sync In; empty: none
  std::array<CpuAssignment, 6> threads;
  std::string_view ddsProfile;  // relative to board/, e.g. "raspberry-pi-5/cyclonedds.xml"
  std::string_view notes;
};

// The pipeline's threads (firmware's table must list exactly these).
inline constexpr std::array<std::string_view, 6> kThreadNames = {
    "capture.master", "capture.sub", "track", "publish", "gpio", "usb"};

constexpr bool validate(const BoardSpec& b) {
  if (b.name.empty() || b.gpioChip.empty() || b.triggerLine.empty() || b.interlockLine.empty() ||
      b.ledLine.empty() || b.ddsProfile.empty() || b.cpuCount < 2) {
    return false;
  }
  const std::string_view lines[] = {b.triggerLine, b.interlockLine, b.ledLine, b.syncLine};
  for (std::size_t i = 0; i < 4; ++i) {
    for (std::size_t j = i + 1; j < 4; ++j) {
      if (!lines[i].empty() && lines[i] == lines[j]) return false;  // one line, one role
    }
  }
  for (std::size_t i = 0; i < b.threads.size(); ++i) {
    if (b.threads[i].thread != kThreadNames[i]) return false;  // same order as the names
    if (b.threads[i].cpu < -1 || b.threads[i].cpu >= b.cpuCount) return false;
    if (b.threads[i].priority < 0 || b.threads[i].priority > 99) return false;
  }
  return true;
}

// Every board nasion knows; nullptr when the name is unknown.
const BoardSpec* findBoard(std::string_view name) noexcept;
std::size_t boardCount() noexcept;
const BoardSpec& boardAt(std::size_t i) noexcept;

}  // namespace nasion::board
