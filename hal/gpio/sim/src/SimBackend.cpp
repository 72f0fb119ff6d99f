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

core::Expected<std::unique_ptr<InputLine>> SimBackend::requestInput(const std::string& line, Edge) {
  if (!exists(line)) return core::makeError("gpio: sim: line '" + line + "': no such line");
  auto in = std::make_unique<SimInput>();
  m_inputs[line] = in.get();
  return std::unique_ptr<InputLine>(std::move(in));
}

core::Expected<std::unique_ptr<OutputLine>> SimBackend::requestOutput(const std::string& line) {
  if (!exists(line)) return core::makeError("gpio: sim: line '" + line + "': no such line");
  auto out = std::make_unique<SimOutput>();
  m_outputs[line] = out.get();
  return std::unique_ptr<OutputLine>(std::move(out));
}

SimInput* SimBackend::input(const std::string& line) const {
  auto it = m_inputs.find(line);
  return it == m_inputs.end() ? nullptr : it->second;
}

SimOutput* SimBackend::output(const std::string& line) const {
  auto it = m_outputs.find(line);
  return it == m_outputs.end() ? nullptr : it->second;
}

}  // namespace nasion::hal::gpio
