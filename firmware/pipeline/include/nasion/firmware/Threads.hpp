// Every thread the appliance starts, in one table keyed by board::ThreadId (ARCHITECTURE.md,
// section 6): its name and what runs on it. The board attaches each thread's CPU and priority
// (board/<name>/Board.hpp); startThread() applies them (SCHED_FIFO where permitted, else the
// default policy). Nothing else in nasion starts threads; Cyclone DDS's own threads are
// configured by its XML profile.
#pragma once

#include <array>
#include <functional>
#include <string_view>
#include <thread>

#include "nasion/board/Board.hpp"

namespace nasion::firmware {

using board::ThreadId;

struct ThreadSpec {
  ThreadId id;
  const char* name;  // at most 15 characters (pthread names)
  const char* runs;  // the stage on it
};

inline constexpr std::array<ThreadSpec, board::kThreadCount> kThreads = {{
    {ThreadId::CaptureMaster, "capture.master", "CaptureStage (master device)"},
    {ThreadId::CaptureSubordinate, "capture.sub", "CaptureStage (subordinate device)"},
    {ThreadId::Track, "track", "PairingStage + PoseStage (the tracker, the state machine)"},
    {ThreadId::Publish, "publish", "PublishStage (DDS, pose CSV, live view)"},
    {ThreadId::Gpio, "gpio", "GpioStage (trigger, interlock, LED)"},
    {ThreadId::SyncOut, "sync.out", "SyncOutput (30 Hz sync pulses to the master's Sync In)"},
    {ThreadId::Usb, "usb", "UsbMonitorStage (Kinect hotplug)"},
    {ThreadId::PulseIo, "pulse.io", "PulseIoStage (pulse log, TriggerEvent, nasion/command)"},
    {ThreadId::Igtl, "igtl", "IgtlStage (OpenIGTLink server, where igtl.enabled)"},
    {ThreadId::Record, "record", "RecordStage (the session to disk, where output.record)"},
}};

constexpr bool validThreadTable() {
  for (std::size_t i = 0; i < kThreads.size(); ++i) {
    if (static_cast<std::size_t>(kThreads[i].id) != i) return false;  // indexed by its key
    if (std::string_view(kThreads[i].name).size() > 15) return false;
  }
  return true;
}
static_assert(validThreadTable(), "one row per ThreadId, in order; names <= 15 chars");

constexpr const char* threadName(ThreadId id) {
  return kThreads[static_cast<std::size_t>(id)].name;
}

// Starts the table's thread: names it and applies the board's CPU and priority.
std::thread startThread(ThreadId id, const board::BoardSpec& board, std::function<void()> body);

}  // namespace nasion::firmware
