// The gpio thread: the TMS trigger (each pulse resolved against the pose history and published,
// none dropped), the interlock (high only while a fresh valid pose is on target) and the status
// LED. Each pose from the publish thread feeds the device->host clock mapping, the pose history
// and the interlock. A fault (the watchdog's) drives the interlock low at once; at the end the
// pulses still waiting are resolved and both outputs go low.
#pragma once

#include <atomic>
#include <cstdint>

#include "nasion/firmware/Config.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/firmware/TriggerStage.hpp"
#include "nasion/hal/clock/ClockMapper.hpp"
#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Interlock.hpp"
#include "nasion/tracking/core/PoseHistory.hpp"

namespace nasion::firmware {

struct GpioLines {
  hal::gpio::InputLine* trigger = nullptr;  // each may be absent (no GPIO backend)
  hal::gpio::OutputLine* interlock = nullptr;
  hal::gpio::OutputLine* led = nullptr;
};

struct GpioStageConfig {
  hal::gpio::InterlockConfig interlock;
  TargetCheck targetCheck = TargetCheck::Operator;
  std::int64_t holdNs = 0;  // how long a pulse waits for the pose of its frame
};

struct GpioStageCounters {
  std::uint64_t interlockRises = 0;
  double interlockHighS = 0;
};

hal::gpio::LedState ledFor(PipelineState s) noexcept;

class GpioStage {
 public:
  GpioStage(GpioQueue& in, TriggerStage& triggers, const GpioLines& lines,
            const GpioStageConfig& config);

  // Until the producer is done and the queue is empty.
  void run(const std::atomic<bool>& producerDone) noexcept;
  // One pass: the poses queued, the trigger, the outputs (the thread body's step).
  void step(std::int64_t nowNs) noexcept;
  // At the end: every waiting pulse resolved, the outputs low.
  void finish() noexcept;
  // From any thread: the interlock goes low and stays low.
  void fault() noexcept { m_fault.store(true); }

  Heartbeat& heartbeat() noexcept { return m_heartbeat; }
  bool done() const noexcept { return m_heartbeat.finished(); }
  GpioStageCounters counters() const noexcept;
  bool interlockLow() const noexcept { return !m_lines.interlock || !m_lines.interlock->level(); }

 private:
  void takePoses(std::int64_t nowNs) noexcept;
  void drive(std::int64_t nowNs) noexcept;

  GpioQueue& m_in;
  TriggerStage& m_triggers;
  GpioLines m_lines;
  GpioStageConfig m_config;
  hal::ClockMapper m_clock{300};
  core::PoseHistory m_history{128};
  hal::gpio::Interlock m_interlock;
  PipelineState m_state = PipelineState::Acquire;
  bool m_checked = false;
  std::int64_t m_lastNs = 0;
  std::atomic<bool> m_fault{false};
  Heartbeat m_heartbeat;
  std::atomic<std::uint64_t> m_rises{0};
  std::atomic<std::int64_t> m_highNs{0};
};

}  // namespace nasion::firmware
