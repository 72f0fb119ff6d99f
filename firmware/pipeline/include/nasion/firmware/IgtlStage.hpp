// The igtl thread: the poses the publish thread offers go out on the OpenIGTLink server
// (comms/igtl). The publish thread only copies a pose into a bounded SPSC queue and wakes the
// server (an eventfd write), so a slow or dead navigation client can never hold up the tracker,
// the publish thread or the interlock; when the queue is full the pose is dropped and counted.
#pragma once

#include <atomic>
#include <cstdint>

#include "nasion/comms/Messages.hpp"
#include "nasion/comms/igtl/IgtlServer.hpp"
#include "nasion/firmware/Stage.hpp"

namespace nasion::firmware {

using IgtlQueue = SpscQueue<comms::IgtlPose, 64>;  // 2 s at 30 Hz

// CLOCK_REALTIME in nanoseconds (OpenIGTLink's time stamps are wall-clock time).
std::int64_t wallNs() noexcept;

class IgtlStage {
 public:
  explicit IgtlStage(comms::IgtlServer* server) : m_server(server) {}

  // The publish thread: one pose (never blocks, never allocates).
  void offer(const comms::HeadPoseMsg& pose, PipelineState state, bool transition,
             const char* reason) noexcept;
  // The igtl thread: until the producer is done and the queue is empty, then STATUS SHUT_DOWN.
  void run(const std::atomic<bool>& producerDone) noexcept;
  // One pass of run() (tests): sends what is queued, polls the sockets for up to timeoutMs.
  void step(int timeoutMs) noexcept;

  bool enabled() const noexcept { return m_server != nullptr; }
  std::uint64_t queueDrops() const noexcept { return m_drops.load(std::memory_order_relaxed); }
  Heartbeat& heartbeat() noexcept { return m_heartbeat; }

  // The capture's wall-clock time: its host monotonic time moved onto CLOCK_REALTIME through the
  // offset between the two clocks now (a pose's host_wall_ns when it has one).
  static std::int64_t captureWallNs(const comms::HeadPoseMsg& pose, std::int64_t monoNow,
                                    std::int64_t wallNow) noexcept;

 private:
  comms::IgtlServer* m_server;
  IgtlQueue m_queue;
  std::atomic<std::uint64_t> m_drops{0};
  Heartbeat m_heartbeat;
};

}  // namespace nasion::firmware
