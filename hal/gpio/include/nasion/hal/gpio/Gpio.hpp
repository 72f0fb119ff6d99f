// GPIO lines behind a small interface: the TMS trigger input, the interlock output, the status
// LED and the optional sync output. Backends: libgpiod (Debian libgpiod 1.6, the v1 API) and sim
// (for tests and replays). Lines are found by the names in the board file, never by number.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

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

class OutputLine {
 public:
  virtual ~OutputLine() = default;  // implementations drive the line low before releasing it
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
};

// Opens a GPIO chip through libgpiod: by name ("gpiochip0"), number, label ("pinctrl-rp1") or
// path. Errors name the chip and, later, the line that is missing.
core::Expected<std::unique_ptr<Backend>> openLibgpiod(const std::string& chip,
                                                      const std::string& consumer = "nasion");

}  // namespace nasion::hal::gpio
