// The simulated GPIO backend, for tests and replays: lines exist by name; tests inject edges
// into inputs and read the level history of outputs.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/SimMirror.hpp"

namespace nasion::hal::gpio {

class SimInput final : public InputLine, public EdgeSink {
 public:
  explicit SimInput(std::size_t capacity = 4096) : m_events(capacity) {}
  // Queues an edge as the kernel would; beyond the capacity the newest are dropped and counted
  // (the kernel's line event FIFO behaves the same way).
  void inject(const EdgeEvent& e) noexcept override;
  std::size_t read(std::span<EdgeEvent> out) noexcept override;
  int fd() const noexcept override { return -1; }
  std::uint64_t overflowed() const noexcept { return m_overflow; }

 private:
  std::mutex m_mutex;
  std::vector<EdgeEvent> m_events;  // ring, sized at construction
  std::size_t m_head = 0, m_count = 0;
  std::uint64_t m_overflow = 0;
};

// Lock-free, as OutputLine::set must be (the fail-safe signal handler calls it).
class SimOutput final : public OutputLine {
 public:
  bool set(bool high) noexcept override {
    m_level.store(high);
    m_writes.fetch_add(1);
    if (SimMirrorSlot* m = m_mirror.load()) SimMirror::record(*m, high);
    return !m_failWrites.load();
  }
  bool level() const noexcept override { return m_level.load(); }
  std::uint64_t writes() const noexcept { return m_writes.load(); }
  void failWrites(bool fail) noexcept { m_failWrites.store(fail); }
  // Every write also goes to this slot of a mirror (another process watches the line).
  void mirrorTo(SimMirrorSlot* slot) noexcept { m_mirror.store(slot); }

 private:
  std::atomic<SimMirrorSlot*> m_mirror{nullptr};
  std::atomic<bool> m_level{false};
  std::atomic<bool> m_failWrites{false};
  std::atomic<std::uint64_t> m_writes{0};
};

// Hands out lines with the given names. The backend owns each line's state, so tests can drive
// and inspect a line before, while and after it is requested; releasing an output drives it low,
// as the libgpiod backend does.
class SimBackend final : public Backend {
 public:
  explicit SimBackend(std::vector<std::string> lines) : m_names(std::move(lines)) {}
  // The outputs' writes also go to a mirror file (SimMirror.hpp), created with a slot per line.
  core::Status mirrorTo(const std::string& path);
  core::Expected<std::unique_ptr<InputLine>> requestInput(const std::string& line,
                                                          Edge edge) override;
  core::Expected<std::unique_ptr<OutputLine>> requestOutput(const std::string& line) override;
  EdgeSink* edgeSink(const std::string& line) noexcept override { return input(line); }
  SimInput* input(const std::string& line) const;
  SimOutput* output(const std::string& line) const;

 private:
  bool exists(const std::string& line) const;
  std::vector<std::string> m_names;
  std::optional<SimMirror> m_mirror;
  std::map<std::string, std::unique_ptr<SimInput>> m_inputs;
  std::map<std::string, std::unique_ptr<SimOutput>> m_outputs;
};

}  // namespace nasion::hal::gpio
