#include <algorithm>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::hal::gpio {

void SimInput::inject(const EdgeEvent& e) noexcept {
  std::lock_guard<std::mutex> lock(m_mutex);
  if (m_count == m_events.size()) {
    ++m_overflow;
    return;
  }
  m_events[(m_head + m_count) % m_events.size()] = e;
  ++m_count;
}

std::size_t SimInput::read(std::span<EdgeEvent> out) noexcept {
  std::lock_guard<std::mutex> lock(m_mutex);
  std::size_t n = 0;
  while (n < out.size() && m_count > 0) {
    out[n++] = m_events[m_head];
    m_head = (m_head + 1) % m_events.size();
    --m_count;
  }
  return n;
}

bool SimBackend::exists(const std::string& line) const {
  return std::find(m_names.begin(), m_names.end(), line) != m_names.end();
}

namespace {

class InputHandle final : public InputLine {
 public:
  explicit InputHandle(SimInput& line) : m_line(line) {}
  std::size_t read(std::span<EdgeEvent> out) noexcept override { return m_line.read(out); }
  int fd() const noexcept override { return -1; }

 private:
  SimInput& m_line;
};

class OutputHandle final : public OutputLine {
 public:
  explicit OutputHandle(SimOutput& line) : m_line(line) {}
  ~OutputHandle() override { (void)m_line.set(false); }  // released: low
  bool set(bool high) noexcept override { return m_line.set(high); }
  bool level() const noexcept override { return m_line.level(); }

 private:
  SimOutput& m_line;
};

}  // namespace

core::Expected<std::unique_ptr<InputLine>> SimBackend::requestInput(const std::string& line, Edge) {
  if (!exists(line)) return core::makeError("gpio: sim: line '" + line + "': no such line");
  auto& in = m_inputs[line];
  if (!in) in = std::make_unique<SimInput>();
  return std::unique_ptr<InputLine>(std::make_unique<InputHandle>(*in));
}

core::Expected<std::unique_ptr<OutputLine>> SimBackend::requestOutput(const std::string& line) {
  if (!exists(line)) return core::makeError("gpio: sim: line '" + line + "': no such line");
  auto& out = m_outputs[line];
  if (!out) out = std::make_unique<SimOutput>();
  if (m_mirror) out->mirrorTo(m_mirror->slot(line));
  (void)out->set(false);  // outputs start low
  return std::unique_ptr<OutputLine>(std::make_unique<OutputHandle>(*out));
}

core::Status SimBackend::mirrorTo(const std::string& path) {
  auto m = SimMirror::create(path, m_names);
  if (!m.ok()) return m.error();
  m_mirror.emplace(std::move(*m));
  for (auto& [name, out] : m_outputs) out->mirrorTo(m_mirror->slot(name));
  return core::Ok{};
}

SimInput* SimBackend::input(const std::string& line) const {
  auto it = m_inputs.find(line);
  return it == m_inputs.end() ? nullptr : it->second.get();
}

SimOutput* SimBackend::output(const std::string& line) const {
  auto it = m_outputs.find(line);
  return it == m_outputs.end() ? nullptr : it->second.get();
}

}  // namespace nasion::hal::gpio
