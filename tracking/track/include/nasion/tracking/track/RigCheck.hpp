// The rig's consistency, online: does the rig still agree with its calibration (rig.json's
// ref_T_sub)? The tracker fits the head to each camera alone (its landmarks and its depth image)
// from the fused pose, every few frames; with a true ref_T_sub both fits are the same pose, and
// with a subordinate that has moved by B since it was calibrated they differ by
//   delta = ref_T_head(subordinate alone) * ref_T_head(master alone)^-1
//         = ref_T_sub(rig.json) * ref_T_sub(true)^-1,
// whatever the head does. RigMonitor keeps these samples over a sliding window, takes their
// component-wise median (robust to a bad single-camera fit) and flags the rig as suspect when the
// median disagreement displaces the head by more than maxDisplacementMm or turns it by more than
// maxRotationDeg; it clears only once the disagreement is below clearFraction of both (a rig
// that was bumped does not come back by itself: the evidence must). Pure; fixed capacity;
// nothing allocates.
//
// The reference (sinceStart): a PHM's shape error biases each single-camera fit, so the two
// disagree on a sound rig too (by 2-2.5 deg with a PHM 1.5 mm RMS off the head), and by an amount
// that moves little from frame to frame. With sinceStart the decision is on the change of the
// median disagreement since the first full window (the rig as it was when the check began):
//   change = median(window) * median(first window)^-1,
// which a bump moves by the bump and the PHM's error does not. A rig already wrong at the start
// is the calibration's to catch (`nasion calibrate`, `nasion rig-check`), not this monitor's.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::track {

using core::Se3;
using core::Vec3;

// What a sample of the disagreement is: the head fitted to each camera alone (its landmarks and
// depth against the PHM), or the two depth cameras' readings of the face aligned to each other
// (depth::depthAgreement: no PHM in the measurement, so the PHM's shape error does not move it).
enum class RigStatistic : std::uint8_t { CameraFits, DepthAgreement };

struct RigCheckConfig {
  // On by default. With the depth cameras' agreement judged since the start there were no false
  // alarms over 3 subjects x 2 seeds x (exact PHM, PHM 1.5 mm RMS off), 16 s of random motion
  // each, in the 8 s before a 0.5 deg bump (the change was at most 0.63 mm / 0.18 deg), and every
  // bump was flagged within 1.03 s (tests/hil/rig_check_figures); the robustness bench's harsh
  // case (900 mm, doubled depth noise, blur, a hand, drops) reads at most 0.55 mm on its sound
  // rig. (It read 3 mm, and the check was off, until the window's median was taken about the
  // head: RigMonitor::medianDisagreement.) The single-camera fits against a PHM 1.5 mm off
  // disagree by 2-2.5 deg on a sound rig, moving by up to 0.7 deg as the head turns, so they suit
  // an exact PHM only (statistic CameraFits).
  bool enabled = true;
  // Judge the change since the first full window (true), or the disagreement itself (false: only
  // meaningful with a PHM that is exact to sensor precision).
  bool sinceStart = true;
  RigStatistic statistic = RigStatistic::DepthAgreement;
  // Suspect: the poses are published as not valid (a pose that might be wrong is not valid);
  // false: they stay valid and are flagged (kCalibrationSuspect).
  bool invalidate = true;
  int everyFrames = 2;   // one pair of single-camera fits every N tracked frames
  double windowS = 2.0;  // the sliding window of samples
  // Fewer in the window: no new decision. A head turned past the landmarks' range gives no
  // samples for a while, and a median of a few samples from the edge of that range is noise.
  int minSamples = 12;
  double maxDisplacementMm = 1.5;  // of the head (its origin, the nasion) by the disagreement
  double maxRotationDeg = 0.3;
  double clearFraction = 0.5;
  // A single-camera fit counts only within these (else the sample is skipped).
  double maxCameraReprojRmsPx = 4.0;
  double maxCameraIcpRmsMm = 2.5;
  int minCameraLandmarks = 12;
  int minCameraDepthPoints = 150;
  // A depth-agreement sample only when the depth cameras measured at least this share of the face
  // points facing them (Quality::depthCoverage): a face partly nearer than their range leaves a
  // sliver whose alignment is biased (the robustness bench's 500 mm case: 52.8 % valid with the
  // check, 58.9 % without).
  double minDepthCoverage = 0.5;
};

// What the monitor says now. displacementMm and rotationDeg are of the window's median
// disagreement (-1 before the window first held minSamples).
struct RigConsistency {
  double displacementMm = -1;
  double rotationDeg = -1;
  int samples = 0;  // in the window
  bool suspect = false;
  bool referenced = false;  // sinceStart: the reference window was taken (decisions from then on)
};

class RigMonitor {
 public:
  static constexpr std::size_t kCapacity = 128;  // samples; the oldest go first beyond it

  explicit RigMonitor(const RigCheckConfig& config = {}) : m_config(config) {}
  // One sample at master device time tUs: delta = ref_T_head(sub alone) * ref_T_head(master
  // alone)^-1, in S_ref.
  void add(std::int64_t tUs, const Se3& delta) noexcept;
  // The window at tUs (older samples dropped), with the head's origin at headMm (S_ref): the
  // displacement there, the rotation, and the decision.
  const RigConsistency& update(std::int64_t tUs, const Vec3& headMm) noexcept;
  const RigConsistency& state() const noexcept { return m_state; }
  // The median disagreement of the window about the point centreMm (S_ref): per component, of
  // each sample's displacement of that point and of its rotation vector, put back together as a
  // rotation about it (identity when the window is empty). About the head, not S_ref's origin: a
  // sample's translation at the master camera is mostly its rotation's lever arm (0.5 deg at 700
  // mm is 6 mm), so medians of log() components taken separately mix one sample's rotation with
  // another's lever arm, and read millimetres at the head where no sample did.
  Se3 medianDisagreement(const Vec3& centreMm = Vec3::Zero()) const noexcept;
  // sinceStart: the first full window's median disagreement (identity before it).
  const Se3& reference() const noexcept { return m_reference; }
  void reset() noexcept;

 private:
  struct Sample {
    std::int64_t tUs = 0;
    Se3 delta;  // the disagreement as given to add()
  };
  RigCheckConfig m_config;
  std::array<Sample, kCapacity> m_samples{};
  std::size_t m_first = 0, m_count = 0;  // a ring: m_samples[(m_first + i) % kCapacity]
  RigConsistency m_state;
  Se3 m_reference;
};

}  // namespace nasion::track
