// The interlock's last line of defence inside the process: on SIGABRT, SIGSEGV, SIGBUS, SIGFPE
// and SIGILL (a crash), and on SIGHUP, SIGINT and SIGTERM (asked to stop), a signal handler drives
// the armed interlock (and the heartbeat line, so that the watchdog relay drops too) low,
// async-signal-safe (OutputLine::set is lock-free and does not allocate, see hal/gpio/Gpio.hpp);
// the trip is latched before the write. A crash holds the lines low for 1 ms and writes them low
// again (a gpio thread that read the latch just before it could have written high in between),
// hil.run watches that through the lines' mirror in a real `nasion run`. A crash is then re-raised
// with its default action (core dump, exit status); a stop request sets the stop flag so that the
// appliance ends in order (every pulse logged). Once tripped, the gpio thread keeps the line low
// (GpioStage reads tripped()). What no handler can catch (SIGKILL, a hung kernel, power) is the
// hardware's to handle: board/README.md.
#pragma once

#include <atomic>

#include "nasion/hal/gpio/Gpio.hpp"

namespace nasion::firmware::failsafe {

// Installs the handlers (idempotent). `stop`, if given, is set on SIGHUP, SIGINT and SIGTERM.
void installHandlers(std::atomic<bool>* stop) noexcept;
// The lines the handlers drive low; nullptr clears one. Arm after the lines exist (a new run: an
// earlier run's trip is forgotten; a stop asked for meanwhile is in the stop flag), disarm
// before they are destroyed.
void arm(hal::gpio::OutputLine* interlock, hal::gpio::OutputLine* heartbeat) noexcept;
void disarm() noexcept;
// A signal drove the lines low (latched for the run).
bool tripped() noexcept;
int trippedBy() noexcept;  // the signal number, 0 if none

}  // namespace nasion::firmware::failsafe
