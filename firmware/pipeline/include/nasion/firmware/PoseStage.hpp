// The track thread: the pairing stage's work through the TrackStage (decode, the tracker), the
// state machine, and each result as a pose for the publish thread. Pairs skipped behind a
// detection frame are the acquisition's cost (there was no pose to be late); any other skip is a
// steady-state drop.
#pragma once

#include <atomic>
#include <cstdint>

#include "nasion/firmware/PairingStage.hpp"
#include "nasion/firmware/RunStats.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/firmware/StateMachine.hpp"
#include "nasion/firmware/TrackStage.hpp"

namespace nasion::firmware {

struct PoseStageConfig {
  track::Method method = track::Method::Fused;
  std::size_t stallAfter = 0;  // tests: stop the heartbeat after this many poses (0: never)
};

struct PoseStageCounters {
  std::uint64_t skippedAcquiring = 0, skippedTracking = 0, publishDrops = 0;
};

// The published status of a state (DEGRADED split by what is missing).
comms::TrackingStatus statusFor(PipelineState s, std::uint8_t degraded) noexcept;
comms::TrackingMethod methodFor(track::Method m) noexcept;

class PoseStage {
 public:
  PoseStage(PairingStage& pairing, TrackStage& track, StateMachine& states, PoseQueue& out,
            RunStats& stats, const PoseStageConfig& config)
      : m_pairing(pairing),
        m_track(track),
        m_states(states),
        m_out(out),
        m_stats(stats),
        m_config(config) {}

  void run(const std::atomic<bool>& stop) noexcept;
  // One pair (or a master alone) through the tracker and out as a pose.
  void process(hal::CapturePair& work) noexcept;

  Heartbeat& heartbeat() noexcept { return m_heartbeat; }
  bool done() const noexcept { return m_heartbeat.finished(); }
  PoseStageCounters counters() const noexcept;

 private:
  void countSkips() noexcept;
  // The state moved without a frame (time, a requested FAULT): out as a status.
  void emitStatus(std::int64_t nowNs) noexcept;
  PairingStage& m_pairing;
  TrackStage& m_track;
  StateMachine& m_states;
  PoseQueue& m_out;
  RunStats& m_stats;
  PoseStageConfig m_config;
  Heartbeat m_heartbeat;
  std::uint64_t m_seq = 0;
  bool m_detected = false;  // the last frame ran the face detector (acquisition)
  std::int64_t m_lastDeviceUs = 0, m_lastFrameNs = 0;
  std::uint64_t m_skipsSeen = 0;
  std::atomic<std::uint64_t> m_skippedAcq{0}, m_skippedTrk{0}, m_publishDrops{0};
};

}  // namespace nasion::firmware
