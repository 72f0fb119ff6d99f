// Turns the trigger line's edges into TMS pulses: the configured edge only, contact bounce
// merged (debounce), and a storm of edges (a loose wire, interference) recognised, rate-limited
// and counted instead of flooding the pipeline. In a storm the box also reports a fault: real
// stimulators fire at most a few hundred pulses per second. Pure logic, no allocation.
#pragma once

#include <cstdint>

#include "nasion/hal/gpio/Gpio.hpp"

namespace nasion::hal::gpio {

struct TriggerConfig {
  Edge edge = Edge::Rising;
  std::int64_t debounceNs = 200'000;  // edges closer than this to the last pulse are bounce
  double stormRateHz = 1000.0;        // above this sustained rate the line is storming
  std::int64_t stormWindowNs = 20'000'000;
};

enum class EdgeVerdict : std::uint8_t { Pulse, WrongEdge, Bounce, Storm };

struct TriggerCounters {
  std::uint64_t pulses = 0;
  std::uint64_t wrongEdge = 0;
  std::uint64_t bounces = 0;
  std::uint64_t stormEdges = 0;  // edges swallowed while storming
  std::uint64_t storms = 0;      // storm episodes
};

class TriggerFilter {
 public:
  explicit TriggerFilter(const TriggerConfig& c) : m_c(c) {}
  EdgeVerdict process(const EdgeEvent& e) noexcept;
  bool storming() const noexcept { return m_storming; }
  const TriggerCounters& counters() const noexcept { return m_counters; }
  std::uint64_t pulseSequence() const noexcept { return m_counters.pulses; }

 private:
  TriggerConfig m_c;
  TriggerCounters m_counters;
  bool m_havePulse = false;
  std::int64_t m_lastPulseNs = 0;
  std::int64_t m_windowStartNs = 0;
  std::uint64_t m_windowEdges = 0;
  bool m_storming = false;
};

}  // namespace nasion::hal::gpio
