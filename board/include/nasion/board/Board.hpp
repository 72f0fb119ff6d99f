// The facts of one box: GPIO chip and line names, the CPU assignment of each pipeline thread,
// the DDS profile. Data only: constexpr tables, checked at compile time by validate().
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace nasion::board {

// Every thread nasion starts. Firmware's thread table (nasion/firmware/Threads.hpp) names each
// and says what runs on it; a board attaches a CPU and a priority to each, by this key.
enum class ThreadId : std::uint8_t {
  CaptureMaster,
  CaptureSubordinate,
  Track,
  Publish,
  Gpio,
  SyncOut,
  Usb,
  PulseIo,
  Igtl,    // the OpenIGTLink server (comms/igtl); SCHED_OTHER on every board: it never preempts
           // the tracker or the gpio thread
  Record,  // `nasion run --record`: the recording's writer; SCHED_OTHER, never pinned to the
           // tracker's CPU on a box that pins
  Count
};
inline constexpr std::size_t kThreadCount = static_cast<std::size_t>(ThreadId::Count);

struct CpuAssignment {
  ThreadId thread;
  int cpu;       // -1: not pinned
  int priority;  // SCHED_FIFO priority, 0: SCHED_OTHER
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
  // Optional: a square wave while the gpio thread runs, into a retriggerable monostable (a
  // watchdog relay) in series with the interlock, so that a dead or frozen process cannot hold
  // the stimulator enabled (board/README.md). Empty: none.
  std::string_view heartbeatLine;
  // Optional: the operator's confirmation that the coil is on target (a button or foot pedal to
  // GND with a pull-up; each press is a rising edge after release). Empty: none.
  std::string_view confirmLine;
  std::array<CpuAssignment, kThreadCount> threads;  // each thread once, in any order
  std::string_view ddsProfile;  // relative to board/, e.g. "raspberry-pi-5/cyclonedds.xml"
  std::string_view notes;
};

constexpr bool validate(const BoardSpec& b) {
  if (b.name.empty() || b.gpioChip.empty() || b.triggerLine.empty() || b.interlockLine.empty() ||
      b.ledLine.empty() || b.ddsProfile.empty() || b.cpuCount < 2) {
    return false;
  }
  const std::string_view lines[] = {b.triggerLine, b.interlockLine, b.ledLine,
                                    b.syncLine,    b.heartbeatLine, b.confirmLine};
  for (std::size_t i = 0; i < 6; ++i) {
    for (std::size_t j = i + 1; j < 6; ++j) {
      if (!lines[i].empty() && lines[i] == lines[j]) return false;  // one line, one role
    }
  }
  std::array<int, kThreadCount> seen{};
  for (const CpuAssignment& t : b.threads) {
    const auto id = static_cast<std::size_t>(t.thread);
    if (id >= kThreadCount || seen[id]++ != 0) return false;  // every thread exactly once
    if (t.cpu < -1 || t.cpu >= b.cpuCount) return false;
    if (t.priority < 0 || t.priority > 99) return false;
  }
  return true;
}

// The board's CPU and priority for a thread (validate() guarantees it is listed).
constexpr CpuAssignment placement(const BoardSpec& b, ThreadId id) {
  for (const CpuAssignment& t : b.threads) {
    if (t.thread == id) return t;
  }
  return {id, -1, 0};
}

// Every board nasion knows; nullptr when the name is unknown.
const BoardSpec* findBoard(std::string_view name) noexcept;
std::size_t boardCount() noexcept;
const BoardSpec& boardAt(std::size_t i) noexcept;

}  // namespace nasion::board
