// The trigger stage: drains the TMS trigger line, keeps real pulses (TriggerFilter), finds the
// head pose at each pulse (clock mapping + pose history), appends it to the pulse log and
// publishes a TriggerEvent. Runs on the gpio thread; no heap allocation per pulse.
#pragma once

#include <array>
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

  // Handles every edge waiting on the line and resolves each pulse at once; returns the number
  // of pulses.
  std::size_t run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                  const core::PoseHistory& history) noexcept {
    return run(line, clock, history, 0, 0);
  }
  // The same, but a pulse waits up to holdNs (CLOCK_MONOTONIC, from its edge) for a pose at or
  // after it, so that it is interpolated rather than extrapolated: the tracker's pose for the
  // frame of the pulse arrives one latency later. Pulses are logged and published in order; when
  // more than kMaxPending wait, the oldest is resolved at once. None is ever dropped.
  std::size_t run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                  const core::PoseHistory& history, std::int64_t nowNs,
                  std::int64_t holdNs) noexcept;
  // Resolves every waiting pulse with what the history holds (at shutdown).
  void flush(const hal::ClockMapper& clock, const core::PoseHistory& history) noexcept;
  std::size_t pending() const noexcept { return m_pendingCount; }
  static constexpr std::size_t kMaxPending = 256;

  const hal::gpio::TriggerFilter& filter() const noexcept { return m_filter; }
  const TriggerStageCounters& counters() const noexcept { return m_counters; }

 private:
  struct Pending {
    std::uint64_t seq = 0;
    std::int64_t kernelNs = 0;
  };
  void resolve(const Pending& p, const hal::ClockMapper& clock,
               const core::PoseHistory& history) noexcept;
  hal::gpio::TriggerFilter m_filter;
  std::array<Pending, kMaxPending> m_pending{};
  std::size_t m_pendingHead = 0, m_pendingCount = 0;
  std::int64_t m_framePeriodUs;
  comms::Publisher* m_publisher;
  hal::gpio::PulseLog* m_log;
  TriggerStageCounters m_counters;
};

}  // namespace nasion::firmware
