// The head tracker: landmarks in both color images, depth from both devices and the subject's
// PHM in; ref_T_head with its 6x6 covariance and quality figures out. Pure (no threads, devices or
// DDS); the caller decodes the image regions the tracker asks for (planRois) and hands them in.
//
// The tracker fits the landmarks, dispatches to the method's estimator, gates the result and
// keeps the motion model; the estimators are their own units:
//   fused       fusion::FusedSolver::solveFused: one robust Gauss-Newton on SE(3) over the
//               landmark reprojection residuals in both color cameras and point-to-plane
//               residuals of the PHM face against both depth images (projective association);
//               while tracking, when the landmarks fail their gate, the depth term alone under
//               tighter gates (flagged kLandmarksUnusable)
//   stereo      landmark pairs triangulated (DLT + refinement), rigidly aligned to a generic face
//               (tracking/stereo)
//   stereo-phm  the same against the PHM's landmarks
//   mono        PnP of the master camera's landmarks against the generic face (tracking/stereo)
//   mono-phm    the same against the PHM's landmarks
//   depth-phm   point-to-plane ICP of the PHM face to the depth only (tracking/depth),
//               initialised from the prediction, or from stereo-phm when acquiring
//   marle       the MarLe baseline: one camera, face detection every frame, PnP against the
//               generic face from a fixed initial guess, no temporal prior
//
// Memory: every buffer is sized in the constructor from the configuration; track() allocates
// nothing while tracking (face detection, which runs only to acquire, does).
// Covariance: 6x6 in the se(3) tangent space of S_ref, [rho (mm); phi (rad)], left perturbation
// (tracking/core/Lie.hpp), from the Gauss-Newton Hessian scaled by the residuals' chi^2 per dof.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "nasion/tracking/filter/Filter.hpp"
#include "nasion/tracking/fusion/FusedSolver.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"
#include "nasion/tracking/phm/Phm.hpp"
#include "nasion/tracking/track/CameraInput.hpp"
#include "nasion/tracking/track/FaceRegions.hpp"
#include "nasion/tracking/track/MotionModel.hpp"
#include "nasion/tracking/track/RigCheck.hpp"

namespace nasion::track {

using fusion::Quality;

enum class Method : std::uint8_t { Fused, Stereo, StereoPhm, Mono, MonoPhm, DepthPhm, Marle };
const char* toString(Method m) noexcept;
core::Expected<Method> parseMethod(std::string_view text);
inline constexpr Method kAllMethods[] = {Method::Fused, Method::Stereo,  Method::StereoPhm,
                                         Method::Mono,  Method::MonoPhm, Method::DepthPhm,
                                         Method::Marle};

// What a pose was computed from (bits): a degraded pose still counts, and says so.
inline constexpr std::uint8_t kMasterColorMissing = 1;
inline constexpr std::uint8_t kSubordinateColorMissing = 2;
inline constexpr std::uint8_t kMasterDepthMissing = 4;
inline constexpr std::uint8_t kSubordinateDepthMissing = 8;
// The fused method's landmarks failed their gate (a face turned far from the cameras: the 68-point
// fit degrades past about 35 deg of yaw) and the pose is the depth term's alone.
inline constexpr std::uint8_t kLandmarksUnusable = 16;
// The two cameras disagree about the head by more than the rig check allows: the rig has moved
// since it was calibrated (RigCheck.hpp). With RigCheckConfig::invalidate the pose is not valid.
inline constexpr std::uint8_t kCalibrationSuspect = 32;
// The depth cameras measured too little of the face they face (TrackerConfig::minDepthCoverage):
// it is nearer than their range (NFOV unbinned reads nothing under 500 mm), or they are blinded.
// The fused method's pose is the landmarks' alone: not valid unless
// TrackerConfig::landmarksOnlyValid (then DEGRADED_STEREO_ONLY on DDS).
inline constexpr std::uint8_t kDepthOutOfRange = 64;

struct TrackerConfig {
  Method method = Method::Fused;
  landmarks::Subset subset = landmarks::Subset::EyesNoseBrowsMouth;  // the study's best
  std::size_t maxDepthPoints = 1500;  // PHM face points used per depth camera
  int iterations = 8;
  double landmarkSigmaPx = 3.0;  // landmark noise, 1080p pixels
  double depthSigmaMm = 1.5;     // point-to-plane noise
  double landmarkHuberPx = 3.0;
  double depthHuberMm = 3.0;
  double depthGateMm = 15.0;  // association distance (first iterations; halves later)
  // Gates: a pose failing any is published as not valid.
  double maxReprojRmsPx = 5.0;
  double maxIcpRmsMm = 3.5;
  double minInlierRatio = 0.4;
  double maxSigmaMm = 5.0;  // sqrt of the largest translational variance
  double maxJumpMm = 40.0;  // from the prediction
  double maxJumpDeg = 25.0;
  // The fused method's depth-only fallback (landmarks failed their gate) must pass tighter gates.
  // On the protocol's yaw segments it reaches ICP RMS <= 0.84 mm, inliers >= 0.59, sigma <= 0.16 mm
  // with the exact PHM and 1.19 mm, 0.51, 0.24 mm with a 1.5 mm-perturbed one; a hand in front of
  // the face gave 1.39 mm, 0.49, 1.36 mm (and a 6.7 mm error). The sigma separates them best.
  // With the perturbation's rigid part removed (all 1.5 mm RMS of it shape error) the yaw segments
  // reach 1.33 mm at sigma <= 0.17 mm (subject 4): the ICP limit is 1.4 mm, the sigma one holds.
  double fallbackMaxIcpRmsMm = 1.4;
  double fallbackMinInlierRatio = 0.45;
  double fallbackMaxSigmaMm = 0.5;
  // Below this share of the facing face points with a depth reading, the fused method drops the
  // depth term and solves from the landmarks alone (kDepthOutOfRange): what is left of the depth is
  // the silhouette's flying pixels and a sliver of cheek, which bend the pose and fail the inlier
  // gate. A face at 700 mm measures 0.7-0.8; with the nose 30 mm inside the 500 mm limit, under
  // 0.05.
  double minDepthCoverage = 0.2;
  // Whether such a landmarks-only pose may be valid. Not by default: at 450-480 mm (the robustness
  // sweep's 500 mm case, the head moving 50 mm nearer) it is 1.6-2.4 mm and 0.3-1.4 deg off, and 12
  // of 180 frames put a target more than 5 mm away. It is published, not valid, with the reason.
  bool landmarksOnlyValid = false;
  double maxCoastS = 0.5;  // prediction older than this: acquire again
  // Per-landmark quality: after the fused solve, a landmark whose reprojection error exceeds this
  // (full-resolution px) is dropped and the pose solved again without it, as long as at least
  // minLandmarkInlierRatio of the observations remain (else all are kept and the gate decides):
  // one landmark fitted on a shadow or a hair no longer rejects the 50 others. The gate then
  // judges the landmarks kept. Well-fitted landmarks are within 3 px (hil.tracking: RMS 1-2 px).
  double landmarkOutlierPx = 8.0;
  double minLandmarkInlierRatio = 0.75;
  // Re-acquisition without detection (reacquireFromDepth): for this long after the last pose
  // the box saw (valid, or depth-only under the fallback gates), a frame without a prediction
  // first tries the depth term alone from that pose; a solution under the fallback gates places
  // the landmark regions (full resolution, no detector) and the frame acquires from them. 0: off.
  double reacquireFromDepthS = 5.0;
  filter::FilterConfig filter;  // the optional smoothing of the published pose (off by default)
  RigCheckConfig rigCheck;      // the online rig consistency (the fused method only; off)
};

// The rig as the tracker sees it: each device's color and depth camera in S_ref.
struct RigViews {
  View color[2];
  View depth[2];
};

enum class Outcome : std::uint8_t { Tracked, Acquired, NoFace, Rejected };
const char* toString(Outcome o) noexcept;

// Where a frame's time went (ms, steady clock): for the benchmarks.
struct TrackTimes {
  double detectMs = 0;     // face detection (acquisition frames only)
  double landmarksMs = 0;  // the 68-point fits, both cameras
  double initMs = 0;       // the initial pose: triangulation + alignment, or the prediction
  double solveMs = 0;      // the method's solve: fused GN, ICP, PnP or the stereo quality pass
  double rigCheckMs = 0;   // the rig check's two single-camera fits (the frames that run them)
};

struct TrackResult {
  bool valid = false;
  TrackTimes times;
  Outcome outcome = Outcome::NoFace;
  const char* reason = "";  // why a pose was rejected (static text)
  Se3 ref_T_head;
  core::Mat6 covariance = core::Mat6::Identity() * 1e6;
  Quality quality;
  std::uint8_t degraded = 0;  // k...Missing bits
  double depthBiasMm = 0;     // the fused method's running estimate of the depth bias
  RigConsistency rig;         // the rig check's state after this frame
};

// 1-sigma of the head origin's position (mm, the largest axis) from a pose covariance.
double positionSigmaMm(const core::Mat6& cov, const Se3& ref_T_head) noexcept;

class Tracker {
 public:
  // Copies what it needs of the PHM. The detector is shared (used only to acquire, and fit()).
  Tracker(const TrackerConfig& config, const RigViews& rig, const phm::HeadModel& phm,
          landmarks::Detector& detector);

  // Which part of each camera's color image to decode for a frame at tUs.
  void planRois(std::int64_t tUs, Roi out[2]) const noexcept;
  TrackResult track(std::int64_t tUs, const CameraInput in[2]) noexcept;
  // The same with the landmarks fitted by the caller instead of the tracker's detector (the
  // inputs' color regions are not used): another landmark source, or a test's exact landmarks.
  TrackResult track(std::int64_t tUs, const CameraInput in[2],
                    const FittedLandmarks& fitted) noexcept;
  // Forget the motion (the next frame acquires) and the last pose seen (no re-acquisition from
  // depth until the next valid pose).
  void reset() noexcept;
  // Re-acquisition without detection, for a frame at tUs without a prediction (after an
  // occlusion, or when the landmarks failed while the depth still sees the head): the depth term
  // alone (ICP) from the last pose seen within reacquireFromDepthS; when it passes the fallback
  // gates it becomes the frame's seed, so planRois() asks for full-resolution regions around it
  // and track() fits the landmarks there and solves from it (every gate applies; the detector
  // does not run). Call before planRois() with the frame's depth (in[c].depth; color unused).
  // True when a seed was placed. Allocation-free.
  bool reacquireFromDepth(std::int64_t tUs, const CameraInput in[2]) noexcept;

  // The depth term alone from T: point-to-plane ICP of the PHM face against the depth images
  // with projective association (the depth-phm method's solve), for benchmarks against other
  // ICPs. False when it finds no solution.
  bool icp(const CameraInput in[2], Se3& T, int iterations, Quality& q) noexcept;
  // The PHM face points and normals (S_head) the depth term uses, and each depth camera's
  // unprojection rays at z = 1 (per pixel, zero where there is none).
  std::span<const Vec3> facePoints() const noexcept { return m_solver.depthTerm().facePoints(); }
  std::span<const Vec3> faceNormals() const noexcept { return m_solver.depthTerm().faceNormals(); }
  std::span<const Eigen::Vector3f> depthRays(int c) const noexcept {
    return m_solver.depthTerm().rays(c);
  }
  const RigViews& rig() const noexcept { return m_rig; }

  const TrackerConfig& config() const noexcept { return m_config; }
  // The predicted pose at tUs (constant velocity), false when there is none.
  bool predict(std::int64_t tUs, Se3& out) const noexcept;

 private:
  // One frame's context: the prediction, or the seed to look around, and the depth images.
  struct Frame {
    std::int64_t tUs = 0;
    bool hasPrediction = false, hasSeed = false;
    bool trackingDepthOnly = false;  // depth-phm with a prediction: no landmarks
    Se3 predicted, seed;
    depth::DepthImages depth;
    const Se3* prediction() const noexcept { return hasPrediction ? &predicted : nullptr; }
    const Se3* around() const noexcept {
      return hasPrediction ? &predicted : (hasSeed ? &seed : nullptr);
    }
  };
  Frame beginFrame(std::int64_t tUs, const CameraInput in[2], TrackResult& res) noexcept;
  void fitLandmarks(const Frame& f, const CameraInput in[2], TrackResult& res) noexcept;
  TrackResult finishFrame(const Frame& f, TrackResult& res) noexcept;
  bool usesColor(const Frame& f, int camera) const noexcept;
  void collectObservations() noexcept;
  bool initialPose(const Se3* predicted, Se3& T) noexcept;
  bool stereoPose(Se3& T) const noexcept;
  // The methods' solves: true with a pose in res (quality and covariance in res either way).
  bool solveFused(const Frame& f, TrackResult& res) noexcept;
  bool solveStereo(TrackResult& res) noexcept;
  bool solveMono(const Frame& f, TrackResult& res) noexcept;
  bool solveDepth(const Frame& f, TrackResult& res) noexcept;
  // The landmark term's quality and covariance at a pose found otherwise (stereo, PnP).
  bool landmarkQualityAt(const Se3& T, TrackResult& res) const noexcept;
  void gate(const Frame& f, TrackResult& res) noexcept;
  void commit(const Frame& f, TrackResult& res) noexcept;
  // The rig check: a sample from this frame's two single-camera fits (every rigCheck.everyFrames
  // tracked frames with both cameras' landmarks and depth), then the monitor's decision.
  void sampleRig(const Frame& f, const TrackResult& res) noexcept;
  void applyRigCheck(const Frame& f, TrackResult& res) noexcept;
  // The acquisition seed, for the fused method only.
  bool seedAt(std::int64_t tUs, Se3& out) const noexcept;

  TrackerConfig m_config;
  RigViews m_rig;
  landmarks::Detector& m_detector;
  std::array<Vec3, 68> m_phmLandmarks{};
  std::array<Vec3, 68> m_model{};  // the landmarks the method aligns to (PHM or generic)
  std::vector<std::uint8_t> m_subset;
  fusion::FusedSolver m_solver;
  std::vector<fusion::LandmarkObservation> m_obs;      // landmark observations of this frame
  std::vector<fusion::LandmarkObservation> m_inliers;  // those within landmarkOutlierPx
  // The last pose the box saw (valid, or found by reacquireFromDepth), kept through an
  // acquisition's resets: where re-acquisition from depth starts.
  bool m_haveSeen = false;
  std::int64_t m_seenUs = 0;
  Se3 m_seen;
  // Drops the observations beyond landmarkOutlierPx of T and solves again from T; true with the
  // new solution in out.
  bool resolveWithoutOutliers(const Se3& T, const depth::DepthImages& depth,
                              fusion::SolveResult& out) noexcept;
  std::array<landmarks::Point, 68> m_points[2]{};
  bool m_have[2] = {false, false};
  // The depth bias (mm along the rays) estimated by the fused method: the running value and this
  // frame's estimate.
  double m_depthBiasMm = 0.0, m_frameBiasMm = 0.0;
  double m_initMs = 0.0;      // this frame's initialPose() time
  double m_rigCheckMs = 0.0;  // this frame's sampleRig() time
  filter::PoseFilter m_filter;
  FaceRegions m_faces;
  // An acquisition that failed only its landmark gate (the landmarks were fitted in the
  // half-resolution frame the detector searched; its depth gates passed) leaves a seed in the
  // motion model: the next frame fits its landmarks in full-resolution regions around it, then
  // acquires as usual (all gates, no depth-only fallback). Used once, within maxCoastS.
  MotionModel m_motion;
  RigMonitor m_rigMonitor;
  int m_rigFrames = 0;  // tracked frames since the last rig sample
};

}  // namespace nasion::track
