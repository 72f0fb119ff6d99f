// The appliance: BOOT (configuration, every allocation), DISCOVER, then the threads of firmware's
// table until the source ends or a stop is asked for. One capture thread per device (a replayed
// recording at its recorded timing or as fast as possible; live devices need the Azure Kinect
// SDK), the track thread (pairs captures, takes the newest pair and counts the pairs it skips,
// runs the tracker and the state machine), the publish thread (HeadPose, DeviceStatus on every
// transition, the Pose CSV, the live view, sd_notify WATCHDOG) and the gpio thread (the TMS
// trigger -> TriggerEvent + pulse log, the interlock, the LED). Hand-over is through bounded
// lock-free queues of pooled captures; nothing allocates once the threads run. A stage whose
// heartbeat stops for stallS is a FAULT: the interlock goes low and the run ends with exit code 3.
// `nasion run`, `nasion bench pipeline` and the hil tests all run this.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "nasion/comms/Messages.hpp"
#include "nasion/comms/igtl/IgtlServer.hpp"
#include "nasion/firmware/Config.hpp"
#include "nasion/firmware/RecordStage.hpp"
#include "nasion/hal/camera/CapturePairer.hpp"
#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::firmware {

struct ApplianceReport {
  std::size_t poses = 0, valid = 0;
  double wallS = 0, cpuCores = 0;
  double latencyP50Ms = 0, latencyP99Ms = 0, latencyMaxMs = 0;  // pair complete -> published
  double stageP50Ms[3] = {0, 0, 0}, stageP99Ms[3] = {0, 0, 0};  // decode, track, until tracked
  std::uint64_t captureDrops[2] = {0, 0};  // the tracker was behind (paced replay)
  std::uint64_t skippedAcquiring = 0;      // older pairs skipped while acquiring (no pose yet)
  std::uint64_t skippedTracking = 0;       // older pairs skipped in steady state
  std::uint64_t masterAlone = 0;           // a master without its subordinate (degraded)
  hal::PairingCounters pairing;            // what the pairing formed and skipped
  std::uint64_t heapTrims = 0;             // free heap pages handed back (each minute)
  double heapTrimMaxMs = 0;                // the longest of them
  std::uint64_t publishDrops = 0;
  std::uint64_t corruptBlocks[2] = {0, 0};  // damaged blocks the recordings skipped
  std::uint64_t decodeErrors = 0;           // color images that would not decode
  std::uint64_t transitions = 0;
  std::uint64_t pulses = 0, pulsesInvalid = 0, pulseLogFailures = 0;
  std::uint64_t pulsesLost = 0;  // could not be handed to the pulse log (must be 0)
  std::uint64_t stormEdges = 0;  // trigger edges a storm swallowed (each logged as STORM)
  std::uint64_t interlockRises = 0;
  double interlockHighS = 0;
  std::uint64_t confirms = 0;             // the confirm input's presses and nasion/command CONFIRMs
  std::uint64_t confirmsWithoutPose = 0;  // of those, made without a valid pose: not taken
  std::uint64_t commandsAccepted = 0, commandsRefused = 0;  // nasion/command
  bool ddsSecure = false;                                   // DDS Security was on
  bool interlockLowAtExit = true;
  comms::PipelineState finalState = comms::PipelineState::Boot;
  std::string faultReason;
  bool haveTruth = false;
  double rmsdMm = 0, rmsdDeg = 0, failurePct = 0;
  int exitCode = 0;  // 0, or 3 when a stage stalled
  // Cold start, from runAppliance's call: BOOT's steps (the devices or recordings opened, the
  // tracker's models loaded, the rest: DDS, GPIO, outputs), then the first valid pose (-1: none).
  double bootDevicesS = 0, bootTrackerS = 0, bootRestS = 0, firstValidS = -1;
  std::uint64_t deviceLosses[2] = {0, 0}, deviceReopens[2] = {0, 0};  // live: hotplug
  // OpenIGTLink (igtl.enabled): its port, the server's counters, poses its queue dropped.
  std::uint16_t igtlPort = 0;
  comms::IgtlCounters igtl;
  std::uint64_t igtlQueueDrops = 0;
  // output.record: what went into the recording (recordDir empty: none).
  std::string recordDir;
  RecordCounters record;
  std::uint64_t steadyDrops() const noexcept {
    return captureDrops[0] + captureDrops[1] + skippedTracking + publishDrops;
  }
};

struct ApplianceHooks {
  std::atomic<bool>* stop = nullptr;  // set by a signal handler: shut down cleanly
  // On the publish thread after each HeadPose is published (tests: must not allocate).
  std::function<void(const comms::HeadPoseMsg&, comms::PipelineState)> onPose;
  // A GPIO backend owned by the caller (tests inspect its lines); else the configured one.
  hal::gpio::Backend* gpio = nullptr;
  // Tests: make the named stage stop its heartbeat after this many poses (0: never).
  std::size_t stallTrackAfter = 0;
  // Tests (the capture source seam): wraps each opened source (0: master, 1: subordinate), e.g.
  // in one that injects faults (unplugs, drops, timestamp jumps, damaged images).
  std::function<std::unique_ptr<hal::CaptureSource>(int, std::unique_ptr<hal::CaptureSource>)>
      wrapSource;
  // Tests (the pulse log's disk seam): runs on the pulse.io thread before each flush of the
  // pulse log to the disk, e.g. sleeps as a stalled SD card would.
  std::function<void()> beforePulseLogSync;
};

// Runs the appliance. Errors at BOOT (a file, the DDS profile, a GPIO line) are returned; once
// running, the outcome is in the report (exitCode 3 on FAULT).
core::Expected<ApplianceReport> runAppliance(const ApplianceConfig& config,
                                             const ApplianceHooks& hooks = {});

// The summary lines `nasion run` prints.
std::string formatReport(const ApplianceConfig& config, const ApplianceReport& r);

// The modes a live device is started in: the configuration's, in its role on the sync cable
// (0 master, 1 subordinate). `nasion run` and `nasion record` start the devices alike.
hal::DeviceConfig liveDeviceConfig(const SourceConfig& in, int role);

}  // namespace nasion::firmware
