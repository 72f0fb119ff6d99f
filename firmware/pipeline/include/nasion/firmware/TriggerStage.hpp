// The trigger stage: drains the TMS trigger line, keeps real pulses (TriggerFilter), hands each
// pulse's raw edge to the pulse I/O thread at once (it is logged before its pose is known), finds
// the head pose at each pulse (clock mapping + pose history) and hands that over too; the edges a
// storm swallowed are handed over as well. Runs on the gpio thread; never waits on the disk or the
// network (PulseIoStage does that); no heap allocation per pulse.
#pragma once

#include <array>
#include <cstdint>

#include "nasion/firmware/PulseIoStage.hpp"
#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/PulsePose.hpp"
#include "nasion/hal/gpio/Trigger.hpp"

namespace nasion::firmware {

struct TriggerStageCounters {
  std::uint64_t pulses = 0;
  std::uint64_t invalidPoses = 0;
  std::uint64_t stormEdges = 0;       // edges a storm swallowed (each handed over as a STORM row)
  std::uint64_t recordsDeferred = 0;  // the I/O queue was full: a record waited (none dropped)
  std::uint64_t stormRowsLost = 0;    // STORM rows that did not fit the I/O queue (counted)
  std::uint64_t pulsesLost = 0;       // pulses whose pose could not be handed over: must be 0
};

class TriggerStage {
 public:
  // `out` may be nullptr (no log, no DDS: pulses are only counted).
  TriggerStage(const hal::gpio::TriggerConfig& trigger, std::int64_t framePeriodUs, PulseQueue* out)
      : m_filter(trigger), m_framePeriodUs(framePeriodUs), m_out(out) {}

  // Handles every edge waiting on the line and resolves each pulse at once; returns the number
  // of pulses.
  std::size_t run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                  const core::PoseHistory& history) noexcept {
    return run(line, clock, history, 0, 0);
  }
  // The same, but a pulse waits up to holdNs (CLOCK_MONOTONIC, from its edge) for a pose at or
  // after it, so that it is interpolated rather than extrapolated: the tracker's pose for the
  // frame of the pulse arrives one latency later. Pulses are handed over in order; when more
  // than kMaxPending wait, the oldest is resolved at once. None is dropped while the I/O queue
  // has room; a pulse waits (pending) while it has none.
  std::size_t run(hal::gpio::InputLine& line, const hal::ClockMapper& clock,
                  const core::PoseHistory& history, std::int64_t nowNs,
                  std::int64_t holdNs) noexcept;
  // The operator's confirmation at kernelNs, for the log (a CONFIRM row).
  // `kind`: Confirm (the input's edge), CommandConfirm or CommandRelease (nasion/command).
  void logConfirm(std::int64_t kernelNs,
                  hal::gpio::PulseLog::Record kind = hal::gpio::PulseLog::Record::Confirm) noexcept;
  // Resolves every waiting pulse with what the history holds (at shutdown).
  void flush(const hal::ClockMapper& clock, const core::PoseHistory& history) noexcept;
  std::size_t pending() const noexcept { return m_pendingCount; }
  static constexpr std::size_t kMaxPending = 256;

  const hal::gpio::TriggerFilter& filter() const noexcept { return m_filter; }
  const TriggerStageCounters& counters() const noexcept { return m_counters; }
  // Why the stage wants the interlock low (latched), or nullptr: the line storms, or the pulse
  // records cannot be handed over as fast as they come.
  const char* fault() const noexcept { return m_fault; }

 private:
  struct Pending {
    std::uint64_t seq = 0;
    std::int64_t kernelNs = 0;
    std::int64_t wallNs = 0;
    bool edgeHanded = false;  // its EDGE record is in the I/O queue
  };
  void accept(const hal::gpio::EdgeEvent& e, std::int64_t wallOffsetNs,
              const hal::ClockMapper& clock, const core::PoseHistory& history) noexcept;
  bool hand(hal::gpio::PulseLog::Record kind, const hal::gpio::PulsePose& p,
            std::int64_t wallNs) noexcept;
  void handEdges() noexcept;
  // Resolves the oldest pending pulse and hands its pose over; false (still pending) when the
  // I/O queue is full.
  bool resolveOldest(const hal::ClockMapper& clock, const core::PoseHistory& history) noexcept;
  hal::gpio::TriggerFilter m_filter;
  std::array<Pending, kMaxPending> m_pending{};
  std::size_t m_pendingHead = 0, m_pendingCount = 0;
  std::int64_t m_framePeriodUs;
  PulseQueue* m_out;
  TriggerStageCounters m_counters;
  const char* m_fault = nullptr;
  std::uint64_t m_confirms = 0;
};

}  // namespace nasion::firmware
