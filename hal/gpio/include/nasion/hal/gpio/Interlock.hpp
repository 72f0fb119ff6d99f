// The interlock line: high only while the pose is valid, fresh, and the head has moved less
// than a threshold since the last target check; the stimulator can be wired to refuse pulses
// otherwise. Freshness is the pose's age, judged by when its images were captured (host clock),
// not by when the pose arrived: a pose that is late (a slow tracker, a queue that backed up)
// keeps the line low, and the line goes low maxPoseAgeNs after the capture of the last valid
// pose (a stalled tracker counts as lost); low at once when a camera is lost. Fail-safe also on
// every fault (latched until cleared), and when its output is destroyed (the libgpiod backend
// drives the line low before releasing it). Pure logic.
#pragma once

#include <cstdint>
#include <limits>

#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::hal::gpio {

struct InterlockConfig {
  // The oldest a valid pose may be (from its capture) and still hold the line high: a frame
  // period with jitter, plus the latency budget (ARCHITECTURE.md 9: p99 25 ms).
  std::int64_t maxPoseAgeNs = 33'333'333 * 3 / 2 + 25'000'000;
  double maxMotionMm = 3.0;  // since the last target check, at the target point
  double maxMotionDeg = 2.0;
  core::Vec3 targetInHeadMm = core::Vec3::Zero();  // where the coil aims, in S_head
};

enum class InterlockReason : std::uint8_t {
  Ok,
  NoTargetCheck,
  PoseInvalid,
  PoseStale,
  CameraLost,
  Moved,
  Fault
};
const char* toString(InterlockReason r) noexcept;

class Interlock {
 public:
  explicit Interlock(const InterlockConfig& c) : m_c(c) {}

  // A new pose from the tracker; captureNs is when its images were captured (CLOCK_MONOTONIC).
  // A pose older than the newest one seen is ignored (it cannot make the state fresher).
  void onPose(std::int64_t captureNs, const core::Se3& ref_T_head, bool valid) noexcept;
  // The operator confirmed the coil on target with the head at the current pose. False when
  // there is no valid pose to confirm against (the check does not take: the line stays low).
  bool targetCheck() noexcept;
  // The operator released the target (a `release` command): low until the next confirmation.
  void release() noexcept {
    m_haveCheck = false;
    m_movedAway = false;
  }
  // A confirmation's own target point and motion limits (they hold from then on).
  void setTarget(const core::Vec3& targetInHeadMm) noexcept { m_c.targetInHeadMm = targetInHeadMm; }
  void setMotionLimits(double mm, double deg) noexcept {
    m_c.maxMotionMm = mm;
    m_c.maxMotionDeg = deg;
  }
  const InterlockConfig& config() const noexcept { return m_c; }
  void fault() noexcept { m_fault = true; }
  // A camera the pose needs is gone (unplugged, its reads failing): low at once, not after
  // maxPoseAgeNs, until a valid pose from after its return (newer than afterNs, the loss).
  void cameraLost(std::int64_t atNs) noexcept {
    m_cameraLost = true;
    m_lostAtNs = atNs;
  }
  void clearFault() noexcept { m_fault = false; }

  // The level the line must have now, and why.
  bool allowed(std::int64_t nowNs) const noexcept { return reason(nowNs) == InterlockReason::Ok; }
  InterlockReason reason(std::int64_t nowNs) const noexcept;
  // Drives an output line to allowed(nowNs); a failed write latches a fault.
  bool apply(OutputLine& line, std::int64_t nowNs) noexcept;
  // Motion of the target point since the last target check (mm, deg).
  double motionMm() const noexcept { return m_motionMm; }
  double motionDeg() const noexcept { return m_motionDeg; }

 private:
  InterlockConfig m_c;
  bool m_fault = false;
  bool m_haveCheck = false;
  bool m_movedAway = false;  // past a limit since the check (latched until the next check)
  bool m_valid = false;
  bool m_cameraLost = false;
  std::int64_t m_lostAtNs = 0;
  std::int64_t m_newestNs =
      std::numeric_limits<std::int64_t>::min();  // capture time of the newest pose
  std::int64_t m_lastValidNs = 0;
  core::Se3 m_current, m_atCheck;
  double m_motionMm = 0, m_motionDeg = 0;
};

// Status LED patterns: tracking = on, degraded = 1 Hz blink, lost = 4 Hz blink, fault = two
// short flashes every second. Pure function of state and time.
enum class LedState : std::uint8_t { Tracking, Degraded, Lost, Fault };
bool ledLevel(LedState s, std::int64_t nowNs) noexcept;

// The optional sync output driving the master Kinect's Sync In: a 30 Hz train of active-high
// pulses longer than 8 us (the Kinect's minimum). Level at time t, phase-locked to t0.
struct SyncPulseTrain {
  std::int64_t periodNs = 33'333'333;
  std::int64_t widthNs = 100'000;  // 100 us, well above the 8 us minimum
  std::int64_t t0Ns = 0;
  bool levelAt(std::int64_t tNs) const noexcept;
  std::int64_t nextEdgeAfter(std::int64_t tNs) const noexcept;
};

}  // namespace nasion::hal::gpio
