// The gpio thread: the TMS trigger (each pulse resolved against the pose history and handed to
// the pulse I/O thread, none dropped), the interlock (high only while a fresh valid pose of the
// TRACKING state is on target: not DEGRADED, not COASTING), the status LED and, where the board has
// one, the heartbeat line of the interlock's watchdog relay. Each pose from the publish thread
// feeds the device->host clock mapping, the pose history and the interlock. Nothing here waits on a
// disk or the network. A fault (the watchdog's, a storming trigger line, a pulse log that fails or
// backs up, a fail-safe signal) drives the interlock low at once and latches; at the end the pulses
// still waiting are resolved and every output goes low.
#pragma once

#include <atomic>
#include <cstdint>
#include <limits>

#include "nasion/firmware/Config.hpp"
#include "nasion/firmware/PulseIoStage.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/firmware/TriggerStage.hpp"
#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/hal/clock/ClockMapper.hpp"
#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Interlock.hpp"
#include "nasion/tracking/core/PoseHistory.hpp"

namespace nasion::firmware {

struct GpioLines {
  hal::gpio::InputLine* trigger = nullptr;  // each may be absent (no GPIO backend)
  hal::gpio::OutputLine* interlock = nullptr;
  hal::gpio::OutputLine* led = nullptr;
  hal::gpio::OutputLine* heartbeat = nullptr;  // the watchdog relay's input (board-dependent)
  hal::gpio::InputLine* confirm = nullptr;     // the operator's confirm button (board-dependent)
};

struct GpioStageConfig {
  hal::gpio::InterlockConfig interlock;
  TargetCheck targetCheck = TargetCheck::Operator;
  std::int64_t holdNs = 0;  // how long a pulse waits for the pose of its frame
  // The heartbeat line toggles this often while the stage runs and is not faulted (a 100 Hz
  // square wave: a relay that drops after 20 ms without an edge opens within a frame period).
  std::int64_t heartbeatHalfPeriodNs = 5'000'000;
};

struct GpioStageCounters {
  std::uint64_t interlockRises = 0;
  double interlockHighS = 0;
  std::uint64_t confirms = 0;  // operator confirmations (debounced presses and commands)
  // Of those, the ones made without a valid, fully tracked pose: they did not take (low).
  std::uint64_t confirmsWithoutPose = 0;
  std::uint64_t releases = 0;  // nasion/command RELEASEs
};

hal::gpio::LedState ledFor(PipelineState s) noexcept;

class GpioStage {
 public:
  // `io`, if given, is the pulse I/O thread whose failures are this stage's faults, and whose
  // accepted nasion/command samples this stage applies (as presses of the confirm input).
  GpioStage(GpioQueue& in, TriggerStage& triggers, const GpioLines& lines,
            const GpioStageConfig& config, PulseIoStage* io = nullptr);

  // Until the producer is done and the queue is empty.
  void run(const std::atomic<bool>& producerDone) noexcept;
  // One pass: the poses queued, the trigger, the outputs (the thread body's step).
  void step(std::int64_t nowNs) noexcept;
  // At the end: every waiting pulse resolved, the outputs low.
  void finish() noexcept;
  // The fault a stop signal leaves (the interlock is held low; the run ends in order).
  static constexpr const char* kSignalled = "a signal drove the interlock low";
  // From any thread: the interlock goes low and stays low. `reason` outlives the stage.
  void fault(const char* reason = "fault") noexcept;
  // Why the interlock is held low for good, or nullptr.
  const char* faultReason() const noexcept { return m_faultReason.load(); }

  Heartbeat& heartbeat() noexcept { return m_heartbeat; }
  bool done() const noexcept { return m_heartbeat.finished(); }
  GpioStageCounters counters() const noexcept;
  bool interlockLow() const noexcept { return !m_lines.interlock || !m_lines.interlock->level(); }
  // The devices whose loss drops the interlock at once (their health, read each pass), instead
  // of a stale pose's maxPoseAgeNs later.
  void watchCameras(const hal::CaptureSource* master,
                    const hal::CaptureSource* subordinate) noexcept {
    m_cameras[0] = master;
    m_cameras[1] = subordinate;
  }

 private:
  void takePoses() noexcept;
  void checkCameras() noexcept;
  void drive(std::int64_t nowNs) noexcept;
  void checkFaults() noexcept;
  void readConfirm() noexcept;
  void readCommands(std::int64_t nowNs) noexcept;
  void confirm(std::int64_t atNs, hal::gpio::PulseLog::Record kind) noexcept;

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
  PulseIoStage* m_io;
  const hal::CaptureSource* m_cameras[2] = {nullptr, nullptr};
  std::atomic<const char*> m_faultReason{nullptr};
  std::int64_t m_lastToggleNs = 0;
  std::int64_t m_lastConfirmNs = std::numeric_limits<std::int64_t>::min() / 2;
  std::atomic<std::uint64_t> m_confirms{0}, m_confirmsWithoutPose{0}, m_releases{0};
  bool m_heartbeatLevel = false;
  Heartbeat m_heartbeat;
  std::atomic<std::uint64_t> m_rises{0};
  std::atomic<std::int64_t> m_highNs{0};
};

}  // namespace nasion::firmware
