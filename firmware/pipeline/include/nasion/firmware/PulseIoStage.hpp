// The pulse I/O thread: what the gpio thread hands over about each TMS pulse (its raw edge at
// once, its head pose when known, the edges a storm swallowed) is written to the pulse log and
// the pose published as a TriggerEvent, here, so that neither the disk (fdatasync on a slow SD
// card) nor the network (a reliable DDS write to a reader that never acknowledges) can ever
// hold up the interlock's decision. The queue between them is bounded; the gpio thread keeps a
// pulse pending rather than drop it when the queue is full. A log write that fails is a FAULT.
// The operator's commands (nasion/command) are read here too, without waiting: each one the
// policy accepts goes to the gpio thread through a small queue, like a press of the confirm
// input; the others are refused and counted.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>

#include "nasion/comms/Bus.hpp"
#include "nasion/firmware/RecordStage.hpp"
#include "nasion/firmware/SpscQueue.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/gpio/PulsePose.hpp"

namespace nasion::firmware {

struct PulseRecord {
  hal::gpio::PulseLog::Record kind = hal::gpio::PulseLog::Record::Pose;
  hal::gpio::PulsePose pulse;  // an Edge or Storm record carries only seq and kernelNs
  std::int64_t wallNs = 0;     // CLOCK_REALTIME of the edge
};

// Most of a second of a 10 kHz storm, or a minute of 50 Hz theta bursts, behind a stalled disk.
using PulseQueue = SpscQueue<PulseRecord, 8192>;

// The operator's commands accepted for the gpio thread (a handful a minute: 16 is plenty).
using CommandQueue = SpscQueue<comms::CommandMsg, 16>;

// Which nasion/command samples the box takes. With DDS Security on, access control has already
// kept out every participant whose signed permissions do not allow publishing the topic: all
// that arrives is from a permitted one. With it off, nobody is authenticated: commands are taken
// only where the configuration says so (dds.allow_unauthenticated_commands).
struct CommandPolicy {
  bool accept = false;
};

struct PulseIoCounters {
  std::uint64_t logged = 0, logFailures = 0;
  std::uint64_t published = 0, publishFailures = 0;
  std::uint64_t commandsAccepted = 0;
  std::uint64_t commandsRefused = 0;  // not permitted (unauthenticated), malformed, or queue full
};

// A command's values are those a configuration could give (gpio.interlock.*'s ranges), or why not.
const char* commandProblem(const comms::CommandMsg& c) noexcept;

class PulseIoStage {
 public:
  // beforeSync (tests, the fault suite: a stalled disk) runs before each flush to the disk.
  PulseIoStage(PulseQueue& in, comms::Publisher* publisher, hal::gpio::PulseLog* log,
               CommandPolicy commands = {}, std::function<void()> beforeSync = {})
      : m_in(in),
        m_publisher(publisher),
        m_log(log),
        m_beforeSync(std::move(beforeSync)),
        m_policy(commands) {}

  // Until the producer is done and the queue is empty.
  void run(const std::atomic<bool>& producerDone) noexcept;
  // Everything queued now: each record written, one flush to the disk for the batch, then the
  // poses published. Returns the records handled. No heap allocation.
  std::size_t drain() noexcept;

  // A log write failed (latched): the gpio thread turns it into a FAULT, interlock low.
  bool failed() const noexcept { return m_failed.load(); }
  Heartbeat& heartbeat() noexcept { return m_heartbeat; }
  bool done() const noexcept { return m_heartbeat.finished(); }
  PulseIoCounters counters() const noexcept;
  // The commands taken from DDS and accepted (the gpio thread pops them).
  CommandQueue& commands() noexcept { return m_commands; }
  // Reads what nasion/command brought, without waiting; returns the commands accepted.
  std::size_t takeCommands() noexcept;

  // output.record: each pulse (its index and device time) also to the recording's trigger track.
  void recordPulsesTo(RecordPulseQueue* q) noexcept { m_record = q; }

 private:
  void publish(const hal::gpio::PulsePose& p) noexcept;
  PulseQueue& m_in;
  RecordPulseQueue* m_record = nullptr;
  comms::Publisher* m_publisher;
  hal::gpio::PulseLog* m_log;
  std::function<void()> m_beforeSync;
  CommandPolicy m_policy;
  CommandQueue m_commands;
  comms::CommandMsg m_received[8];
  static constexpr std::size_t kBatch = 256;
  PulseRecord m_batch[kBatch];
  std::atomic<bool> m_failed{false};
  std::atomic<std::uint64_t> m_logged{0}, m_logFailures{0}, m_published{0}, m_publishFailures{0};
  std::atomic<std::uint64_t> m_commandsAccepted{0}, m_commandsRefused{0};
  Heartbeat m_heartbeat;
};

}  // namespace nasion::firmware
