// What the stages of the appliance share: the messages on the queues between them, each
// thread's heartbeat, and the run's clock. The stages and their wiring: Topology.hpp.
#pragma once

#include <atomic>
#include <cstdint>

#include "nasion/comms/Messages.hpp"
#include "nasion/firmware/SpscQueue.hpp"
#include "nasion/hal/camera/FramePool.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::firmware {

using comms::PipelineState;

// CLOCK_MONOTONIC in nanoseconds (the host clock of ARCHITECTURE.md, section 4).
std::int64_t monotonicNs() noexcept;
// The process's CPU time (user + system) in seconds.
double cpuSeconds() noexcept;

// A thread's proof of progress: a counter of the passes through its loop (each pass waits at most
// a few milliseconds for work), which the watchdog reads. A thread that is stuck in a call stops
// counting; a finished thread says so and is no longer watched.
class Heartbeat {
 public:
  void beat() noexcept { m_beats.fetch_add(1, std::memory_order_relaxed); }
  std::uint64_t beats() const noexcept { return m_beats.load(std::memory_order_relaxed); }
  void finish() noexcept { m_finished.store(true); }
  bool finished() const noexcept { return m_finished.load(); }

 private:
  std::atomic<std::uint64_t> m_beats{0};
  std::atomic<bool> m_finished{false};
};

// The track thread's output: a pose to publish, with what the publish and gpio stages need.
struct PoseOut {
  comms::HeadPoseMsg pose;
  std::int64_t captureNs = 0;  // when the capture pair was complete (latency runs from here)
  PipelineState state = PipelineState::Boot;
  bool transition = false;  // the state machine moved on this frame
  bool statusOnly = false;  // time alone moved it (no frame): a DeviceStatus, no HeadPose
  const char* reason = "";
  // The rig check (track::RigConsistency): the disagreement at the head, mm and deg (-1: not
  // known yet), and whether it flags the calibration.
  float rigMm = -1, rigDeg = -1;
  bool calibrationSuspect = false;
};

// What the gpio thread needs of each pose.
struct GpioPose {
  std::int64_t deviceUs = 0;
  std::int64_t hostNs = 0;     // deviceUs on the run's host clock (the clock mapping's sample)
  std::int64_t captureNs = 0;  // when the images arrived, CLOCK_MONOTONIC: the pose's age runs
                               // from here (the interlock judges freshness by it)
  core::Se3 pose;
  bool valid = false;
  PipelineState state = PipelineState::Boot;
  bool statusOnly = false;  // no frame behind it: not a clock-mapping sample
};

using CaptureQueue = SpscQueue<hal::PooledCapture, 8>;  // a detection frame's worth at 30 Hz
using PoseQueue = SpscQueue<PoseOut, 16>;
using GpioQueue = SpscQueue<GpioPose, 64>;  // the gpio thread drains it every millisecond

// The run's clock: when it started on the host, and the first device time any capture carried.
// A paced replay lays the recording's device time on the host clock from the start; as fast as
// possible, host arrival says nothing about device time, so the trigger edges and the clock
// mapping use the recording's own clock, laid on the host clock the same way.
class RunClock {
 public:
  RunClock(bool fast, std::int64_t startNs) : m_fast(fast), m_startNs(startNs) {}
  // The first device time seen (by either device), set once.
  std::int64_t anchor(std::int64_t deviceUs) noexcept;
  std::int64_t startNs() const noexcept { return m_startNs; }
  // The host time at which a device time falls when the recording is laid on the host clock.
  std::int64_t laidNs(std::int64_t deviceUs) const noexcept {
    return m_startNs + (deviceUs - m_deviceT0.load()) * 1000;
  }
  // The host time of a device time, mapped through a capture that carries both.
  std::int64_t hostNs(std::int64_t deviceUs, std::int64_t captureDeviceUs,
                      std::int64_t captureHostNs) const noexcept {
    return m_fast ? laidNs(deviceUs) : captureHostNs + (deviceUs - captureDeviceUs) * 1000;
  }
  bool fast() const noexcept { return m_fast; }

 private:
  bool m_fast;
  std::int64_t m_startNs;
  std::atomic<std::int64_t> m_deviceT0{-1};
};

}  // namespace nasion::firmware
