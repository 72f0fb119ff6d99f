// Drives the optional sync output: a 30 Hz train of active-high pulses (SyncPulseTrain) on a
// GPIO line, from its own real-time thread (ThreadId::SyncOut of the thread table), with
// absolute-time sleeps so that the period does not drift. The line is left low when the driver
// stops.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

#include "nasion/board/Board.hpp"
#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Interlock.hpp"

namespace nasion::firmware {

class SyncOutput {
 public:
  // The thread runs where the board puts ThreadId::SyncOut.
  SyncOutput(hal::gpio::OutputLine& line, const hal::gpio::SyncPulseTrain& train,
             const board::BoardSpec& board)
      : m_line(line), m_train(train), m_board(board) {}
  ~SyncOutput() { stop(); }
  void start();
  void stop();
  std::uint64_t pulses() const noexcept { return m_pulses.load(); }
  // Largest lateness of an edge behind its schedule, in ns (a figure for the status page).
  std::int64_t worstLatenessNs() const noexcept { return m_worstLateNs.load(); }

 private:
  void loop();
  hal::gpio::OutputLine& m_line;
  hal::gpio::SyncPulseTrain m_train;
  const board::BoardSpec& m_board;
  std::atomic<bool> m_run{false};
  std::atomic<std::uint64_t> m_pulses{0};
  std::atomic<std::int64_t> m_worstLateNs{0};
  std::thread m_thread;
};

}  // namespace nasion::firmware
