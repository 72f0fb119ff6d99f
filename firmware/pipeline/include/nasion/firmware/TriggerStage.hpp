// The trigger stage: drains the TMS trigger line, keeps real pulses (TriggerFilter), finds the
// head pose at each pulse (clock mapping + pose history), appends it to the pulse log and
// publishes a TriggerEvent. Runs on the gpio thread; no heap allocation per pulse.
#pragma once

#include <cstdint>

#include "nasion/comms/Bus.hpp"
#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/PulsePose.hpp"
#include "nasion/hal/gpio/Trigger.hpp"

namespace nasion::firmware {

struct TriggerStageCounters {
  std::uint64_t pulses = 0;
  std::uint64_t published = 0;
  std::uint64_t publishFailures = 0;
  std::uint64_t logFailures = 0;
  std::uint64_t invalidPoses = 0;
};

class TriggerStage {
 public:
  TriggerStage(const hal::gpio::TriggerConfig& trigger, std::int64_t framePeriodUs,
               comms::Publisher* publisher, hal::gpio::PulseLog* log)
      : m_filter(trigger), m_framePeriodUs(framePeriodUs), m_publisher(publisher), m_log(log) {}

  // Handles every edge waiting on the line; returns the number of pulses.
  std::size_t run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                  const core::PoseHistory& history) noexcept;

  const hal::gpio::TriggerFilter& filter() const noexcept { return m_filter; }
  const TriggerStageCounters& counters() const noexcept { return m_counters; }

 private:
  hal::gpio::TriggerFilter m_filter;
  std::int64_t m_framePeriodUs;
  comms::Publisher* m_publisher;
  hal::gpio::PulseLog* m_log;
  TriggerStageCounters m_counters;
};

}  // namespace nasion::firmware
