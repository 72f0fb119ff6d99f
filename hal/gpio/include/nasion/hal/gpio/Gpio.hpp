// GPIO lines behind a small interface: the TMS trigger input, the interlock output, the status
// LED and the optional sync output. Backends, each a library of its own: libgpiod (Debian
// libgpiod 1.6, the v1 API; hal/gpio/libgpiod) and sim (tests and replays; hal/gpio/sim). Lines are
// found by the names in the board file, never by number.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal::gpio {

enum class Edge : std::uint8_t { Rising, Falling, Both };

struct EdgeEvent {
  std::int64_t kernelNs = 0;  // CLOCK_MONOTONIC timestamp from the kernel
  bool rising = true;
};

class InputLine {
 public:
  virtual ~InputLine() = default;
  // Events that arrived, oldest first; never blocks. Returns how many were written.
  virtual std::size_t read(std::span<EdgeEvent> out) noexcept = 0;
  // A file descriptor that becomes readable when events arrive (-1 if the backend has none).
  virtual int fd() const noexcept = 0;
};

// Where edges enter that did not come from a kernel line: a recording's trigger track, replayed
// onto a simulated line. Implementations queue the edge for the line's reader; never blocks.
class EdgeSink {
 public:
  virtual ~EdgeSink() = default;
  virtual void inject(const EdgeEvent& e) noexcept = 0;
};

class OutputLine {
 public:
  virtual ~OutputLine() = default;  // implementations drive the line low before releasing it
  // Must be async-signal-safe (no lock, no allocation: one store or one ioctl), as the fail-safe
  // signal handler drives the interlock low with it (firmware's FailSafe.hpp).
  virtual bool set(bool high) noexcept = 0;
  virtual bool level() const noexcept = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual core::Expected<std::unique_ptr<InputLine>> requestInput(const std::string& line,
                                                                  Edge edge) = 0;
  // Outputs start low.
  virtual core::Expected<std::unique_ptr<OutputLine>> requestOutput(const std::string& line) = 0;
  // The sink that feeds the named input line with edges from elsewhere (a replayed recording),
  // or nullptr where the line's edges come only from the hardware.
  virtual EdgeSink* edgeSink(const std::string& line) noexcept {
    (void)line;
    return nullptr;
  }
};

enum class BackendKind : std::uint8_t { None, Sim, Libgpiod };

// The backend a configuration names: the simulated one (with the given lines) or a libgpiod chip
// (by name "gpiochip0", number, label "pinctrl-rp1" or path). None gives nullptr. Errors name
// the chip. Defined in the hal_gpio_backends library.
core::Expected<std::unique_ptr<Backend>> openBackend(BackendKind kind, const std::string& chip,
                                                     const std::vector<std::string>& simLines);

}  // namespace nasion::hal::gpio
