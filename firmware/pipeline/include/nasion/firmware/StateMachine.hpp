// The appliance's state machine (issue 8): BOOT -> DISCOVER -> ACQUIRE -> TRACKING; TRACKING <->
// COASTING on a brief loss (the pose is predicted and flagged, for at most maxCoastS), then LOST;
// DEGRADED while one camera or one modality is missing and the box tracks with the rest; FAULT
// with a reason (terminal); DEGRADED also while the rig check finds the rig moved since its
// calibration (CALIBRATION_SUSPECT). Frames move it, and so does time alone (onIdle): with no
// frames at all, TRACKING becomes COASTING after two frame periods, LOST after maxCoastS, and FAULT
// after noFramesFaultS. It belongs to the track thread; other threads ask for a FAULT with
// requestFault(), which the owner applies (applyRequests()), so nothing races onFrame.
#pragma once

#include <atomic>
#include <cstdint>

#include "nasion/comms/Messages.hpp"

namespace nasion::firmware {

using comms::PipelineState;

struct StateConfig {
  double maxCoastS = 0.3;          // predicted poses at most this long after the last good one
  double framePeriodS = 1.0 / 30;  // the cameras' (time alone: COASTING after two of them)
  double noFramesFaultS = 0;       // no frame at all this long: FAULT (0: never)
};

struct FrameOutcome {
  std::int64_t tUs = 0;
  bool valid = false;         // the tracker's pose passed its gates
  std::uint8_t degraded = 0;  // track::DegradedBits
  std::int64_t hostNs = 0;    // when the frame was tracked (CLOCK_MONOTONIC; 0: not known)
  // The rig check flags the calibration (track::kCalibrationSuspect): DEGRADED with its reason,
  // whether or not the pose is valid (tracker.rig_check.on_suspect).
  bool calibrationSuspect = false;
};

inline constexpr const char* kCalibrationSuspectReason =
    "calibration suspect: the cameras disagree, the rig moved";
// track::kDepthOutOfRange: the depth cameras barely measure the face; its pose is the landmarks'
// alone (not valid: COASTING, then LOST with this reason; valid under
// TrackerConfig::landmarksOnlyValid: DEGRADED_STEREO_ONLY).
inline constexpr const char* kDepthOutOfRangeReason =
    "the face is nearer than the depth cameras' range (500 mm), or they are blinded";

class StateMachine {
 public:
  explicit StateMachine(const StateConfig& c = {}) : m_config(c) {}
  // BOOT -> DISCOVER -> ACQUIRE, as the devices come up.
  bool devicesFound() noexcept {
    return moveTo(state() == PipelineState::Boot ? PipelineState::Discover : state());
  }
  bool devicesReady() noexcept {
    return moveTo(state() == PipelineState::Discover ? PipelineState::Acquire : state());
  }
  // One frame; returns true when the state changed.
  bool onFrame(const FrameOutcome& f) noexcept;
  // No frame came: time alone moves the state (host clock). Returns true when it changed.
  bool onIdle(std::int64_t nowNs) noexcept;
  // The owner's FAULT (its thread, or after the threads have ended).
  bool fault(const char* reason) noexcept;
  // The cameras' frame period and the no-frames FAULT time, once the devices are open.
  void setTiming(double framePeriodS, double noFramesFaultS) noexcept {
    m_config.framePeriodS = framePeriodS;
    m_config.noFramesFaultS = noFramesFaultS;
  }
  // From any thread: a FAULT the owner applies at its next applyRequests(). `reason` outlives it.
  void requestFault(const char* reason) noexcept;
  bool applyRequests() noexcept;

  PipelineState state() const noexcept { return m_state.load(); }
  const char* reason() const noexcept { return m_reason; }
  std::uint64_t transitions() const noexcept { return m_transitions; }

 private:
  bool moveTo(PipelineState s) noexcept;
  StateConfig m_config;
  std::atomic<PipelineState> m_state{PipelineState::Boot};  // read by the supervisor
  const char* m_reason = "";
  bool m_haveGood = false;
  std::int64_t m_lastGoodUs = 0;
  std::int64_t m_lastGoodNs = 0;   // host time of the last good frame
  std::int64_t m_lastFrameNs = 0;  // host time of the last frame (or of the first idle pass)
  std::atomic<const char*> m_requested{nullptr};
  std::uint64_t m_transitions = 0;
};

}  // namespace nasion::firmware
