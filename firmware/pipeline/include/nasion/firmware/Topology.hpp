// What the box is: its stages, the queues between them and the thread each runs on (F´'s
// topology files, PX4's module list). Nothing else is here: the parts the stages work on are made
// at BOOT (Appliance.cpp), the supervision is the watchdog's, and each stage is its own class.
//
//   capture.master  CaptureStage[0] ─ CaptureQueue ─┐
//   capture.sub     CaptureStage[1] ─ CaptureQueue ─┴► track: PairingStage ► PoseStage
//                                                          │ PoseQueue
//   publish         PublishStage ◄─────────────────────────┘   (DDS, pose CSV, live view)
//                        │ GpioQueue
//   gpio            GpioStage (TMS trigger ◄ master's EdgeSink on a replay, interlock, LED,
//                        │ PulseQueue     heartbeat line)
//   pulse.io        PulseIoStage (the pulse log on disk, TriggerEvent on DDS; nasion/command
//                        │ CommandQueue  read without waiting, accepted ones to the gpio stage)
//   igtl            IgtlStage ◄ IgtlQueue ◄ PublishStage (OpenIGTLink, where enabled)
//   sync.out        SyncOutput (live, where the board has a sync line)
//   usb             UsbMonitorStage (live: Kinect hotplug)
//   record          RecordStage ◄ copies from both capture stages, pulses from pulse.io
//                        (output.record: the session to disk alongside)
//   main thread     Watchdog over every heartbeat above
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <thread>

#include "nasion/firmware/CaptureStage.hpp"
#include "nasion/firmware/GpioStage.hpp"
#include "nasion/firmware/IgtlStage.hpp"
#include "nasion/firmware/PairingStage.hpp"
#include "nasion/firmware/PoseStage.hpp"
#include "nasion/firmware/PublishStage.hpp"
#include "nasion/firmware/RunStats.hpp"
#include "nasion/firmware/SyncOutput.hpp"
#include "nasion/firmware/Threads.hpp"
#include "nasion/firmware/UsbMonitorStage.hpp"
#include "nasion/firmware/Watchdog.hpp"

namespace nasion::firmware {

// What the stages are built from (made and owned by BOOT).
struct TopologyParts {
  const board::BoardSpec* board = nullptr;
  hal::CaptureSource* sources[2] = {nullptr, nullptr};
  hal::gpio::EdgeSink* replayedTriggers = nullptr;  // a replay's trigger track goes here
  TrackStage* track = nullptr;
  StateMachine* states = nullptr;
  comms::Publisher* publisher = nullptr;
  TriggerStage* triggers = nullptr;
  PulseQueue* pulses = nullptr;             // the trigger stage's output
  hal::gpio::PulseLog* pulseLog = nullptr;  // nullptr: no log
  GpioLines lines;
  hal::gpio::OutputLine* syncLine = nullptr;  // nullptr: no sync output
  hal::gpio::SyncPulseTrain syncTrain;
  hal::usb::KinectMonitor* usb = nullptr;  // nullptr: no USB devices to follow (a replay)
  comms::IgtlServer* igtl = nullptr;       // nullptr: no OpenIGTLink server
  RecordStage* record = nullptr;           // nullptr: no recording alongside
  std::string serials[2];                  // the roles' serials (empty: the first units seen)
};

struct TopologyConfig {
  CaptureStageConfig capture;
  PairingStageConfig pairing;
  PoseStageConfig pose;
  PublishStageConfig publish;
  GpioStageConfig gpio;
  std::int64_t stallNs = 2'000'000'000;
  PublishStage::PoseHook onPose;
  std::function<void()> beforePulseLogSync;  // tests: ApplianceHooks::beforePulseLogSync
  CommandPolicy commands;  // which nasion/command samples the pulse.io stage takes
};

class Topology {
 public:
  Topology(const TopologyParts& parts, const TopologyConfig& config, std::int64_t startNs);
  ~Topology();
  // The watchdog's reason when the gpio thread itself is stuck (then the main thread drives the
  // interlock low).
  static constexpr const char* kGpioStalled = "gpio stage stalled";
  Topology(const Topology&) = delete;
  Topology& operator=(const Topology&) = delete;

  // Starts every thread of the table this box runs.
  void start();
  // Asks the sources to stop; the later stages drain what is queued, then end.
  void requestStop() noexcept { m_stop.store(true); }
  bool stopRequested() const noexcept { return m_stop.load(); }
  void join();

  RunClock clock;
  CaptureQueue captureQueues[2];
  PoseQueue poses;
  GpioQueue gpioPoses;
  RunStats stats;
  CaptureStage capture[2];
  PairingStage pairing;
  PoseStage pose;
  IgtlStage igtl;  // before publish, which offers it each pose
  PublishStage publish;
  PulseIoStage pulseIo;
  GpioStage gpio;
  UsbMonitorStage usb;
  SyncOutput* sync() noexcept { return m_sync.get(); }
  Watchdog watchdog;

 private:
  const TopologyParts m_parts;
  std::atomic<bool> m_stop{false}, m_trackDone{false}, m_publishDone{false}, m_gpioDone{false};
  std::atomic<bool> m_pulseIoDone{false};
  std::unique_ptr<SyncOutput> m_sync;
  std::array<std::thread, board::kThreadCount> m_threads;
};

}  // namespace nasion::firmware
