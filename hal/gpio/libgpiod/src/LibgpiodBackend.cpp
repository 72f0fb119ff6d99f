// The libgpiod v1 backend (Debian bookworm: libgpiod 1.6). Edge events carry the kernel's
// CLOCK_MONOTONIC timestamp.
#include <gpiod.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>

#include "nasion/hal/gpio/Libgpiod.hpp"

namespace nasion::hal::gpio {

using core::makeError;

namespace {

class LibgpiodInput final : public InputLine {
 public:
  explicit LibgpiodInput(gpiod_line* line) : m_line(line) {}
  ~LibgpiodInput() override { gpiod_line_release(m_line); }
  std::size_t read(std::span<EdgeEvent> out) noexcept override {
    std::size_t n = 0;
    timespec zero{0, 0};
    while (n < out.size() && gpiod_line_event_wait(m_line, &zero) == 1) {
      gpiod_line_event ev[16];
      const unsigned want = static_cast<unsigned>(std::min<std::size_t>(16, out.size() - n));
      const int got = gpiod_line_event_read_multiple(m_line, ev, want);
      if (got <= 0) break;
      for (int i = 0; i < got; ++i) {
        out[n++] = {static_cast<std::int64_t>(ev[i].ts.tv_sec) * 1'000'000'000 + ev[i].ts.tv_nsec,
                    ev[i].event_type == GPIOD_LINE_EVENT_RISING_EDGE};
      }
    }
    return n;
  }
  int fd() const noexcept override { return gpiod_line_event_get_fd(m_line); }

 private:
  gpiod_line* m_line;
};

class LibgpiodOutput final : public OutputLine {
 public:
  explicit LibgpiodOutput(gpiod_line* line) : m_line(line) {}
  ~LibgpiodOutput() override {
    gpiod_line_set_value(m_line, 0);  // fail low: the interlock must not stay high
    gpiod_line_release(m_line);
  }
  // Async-signal-safe: libgpiod 1.6's gpiod_line_set_value is one GPIOHANDLE_SET_LINE_VALUES
  // ioctl on the line's handle, with its data on the stack (no lock, no allocation).
  bool set(bool high) noexcept override {
    if (gpiod_line_set_value(m_line, high ? 1 : 0) != 0) return false;
    m_level.store(high);
    return true;
  }
  bool level() const noexcept override { return m_level.load(); }

 private:
  gpiod_line* m_line;
  std::atomic<bool> m_level{false};
};

class LibgpiodBackend final : public Backend {
 public:
  LibgpiodBackend(gpiod_chip* chip, std::string name, std::string consumer)
      : m_chip(chip), m_name(std::move(name)), m_consumer(std::move(consumer)) {}
  ~LibgpiodBackend() override { gpiod_chip_close(m_chip); }

  core::Expected<std::unique_ptr<InputLine>> requestInput(const std::string& name,
                                                          Edge edge) override {
    auto line = find(name);
    if (!line.ok()) return line.error();
    int rc = 0;
    switch (edge) {
      case Edge::Rising:
        rc = gpiod_line_request_rising_edge_events(*line, m_consumer.c_str());
        break;
      case Edge::Falling:
        rc = gpiod_line_request_falling_edge_events(*line, m_consumer.c_str());
        break;
      case Edge::Both:
        rc = gpiod_line_request_both_edges_events(*line, m_consumer.c_str());
        break;
    }
    if (rc != 0)
      return makeError(where(name) + ": cannot request edge events: " + std::strerror(errno));
    return std::unique_ptr<InputLine>(new LibgpiodInput(*line));
  }

  core::Expected<std::unique_ptr<OutputLine>> requestOutput(const std::string& name) override {
    auto line = find(name);
    if (!line.ok()) return line.error();
    if (gpiod_line_request_output(*line, m_consumer.c_str(), 0) != 0) {
      return makeError(where(name) + ": cannot request it as an output: " + std::strerror(errno));
    }
    return std::unique_ptr<OutputLine>(new LibgpiodOutput(*line));
  }

 private:
  std::string where(const std::string& line) const {
    return "gpio: chip '" + m_name + "' line '" + line + "'";
  }
  core::Expected<gpiod_line*> find(const std::string& name) {
    gpiod_line* line = gpiod_chip_find_line(m_chip, name.c_str());
    if (line == nullptr) return makeError(where(name) + ": no such line (check the board file)");
    return line;
  }
  gpiod_chip* m_chip;
  std::string m_name, m_consumer;
};

}  // namespace

core::Expected<std::unique_ptr<Backend>> openLibgpiod(const std::string& chip,
                                                      const std::string& consumer) {
  gpiod_chip* c = gpiod_chip_open_lookup(chip.c_str());
  if (c == nullptr) {
    return makeError("gpio: chip '" + chip + "' not found (" + std::strerror(errno) +
                     "); is this the right board file?");
  }
  return std::unique_ptr<Backend>(new LibgpiodBackend(c, chip, consumer));
}

}  // namespace nasion::hal::gpio
