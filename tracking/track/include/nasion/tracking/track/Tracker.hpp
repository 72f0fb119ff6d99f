// The head tracker: landmarks in both color images, depth from both devices and the subject's
// PHM in; ref_T_head with its 6x6 covariance and quality figures out. Pure (no threads, devices or
// DDS); the caller decodes the image regions the tracker asks for (planRois) and hands them in.
//
// Methods (the study's, for evaluation; the box runs Fused):
//   fused       one robust Gauss-Newton on SE(3) over the landmark reprojection residuals in both
//               color cameras and point-to-plane residuals of the PHM face against both depth
//               images (projective association)
//   stereo      landmark pairs triangulated (DLT + refinement), rigidly aligned to a generic face
//   stereo-phm  the same against the PHM's landmarks
//   mono        PnP of the master camera's landmarks against the generic face
//   mono-phm    the same against the PHM's landmarks
//   depth-phm   point-to-plane alignment of the PHM face to the depth only (initialised from the
//               prediction, or from stereo-phm when acquiring)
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

#include "nasion/tracking/landmarks/Landmarks.hpp"
#include "nasion/tracking/phm/Phm.hpp"
#include "nasion/tracking/track/Filter.hpp"
#include "nasion/tracking/track/Geometry.hpp"

namespace nasion::track {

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
  double maxCoastS = 0.5;  // prediction older than this: acquire again
  FilterConfig filter;     // the optional smoothing of the published pose (off by default)
};

// The rig as the tracker sees it: each device's color and depth camera in S_ref.
struct RigViews {
  View color[2];
  View depth[2];
};

struct CameraInput {
  bool color = false;                    // a decoded color region is given
  landmarks::GrayView gray;              // the decoded region
  int offsetX = 0, offsetY = 0;          // its top-left corner in full-resolution pixels
  int scale = 1;                         // 2: decoded at half resolution (acquisition)
  const std::uint16_t* depth = nullptr;  // depth image (depth camera's size), nullptr if none
};

// The part of a color image the tracker wants decoded for the next frame.
struct Roi {
  int x = 0, y = 0, width = 0, height = 0;  // full-resolution pixels
  int scale = 1;                            // 2: the whole frame at half resolution
  bool wanted = true;
};

struct Quality {
  double reprojRmsPx = -1;  // landmarks, both cameras (-1: not used)
  double icpRmsMm = -1;     // depth inliers (-1: not used)
  double inlierRatio = 0;   // depth inliers / associated points
  int landmarks = 0;        // landmark observations used
  int depthPoints = 0;      // depth inliers used
};

enum class Outcome : std::uint8_t { Tracked, Acquired, NoFace, Rejected };
const char* toString(Outcome o) noexcept;

// Where a frame's time went (ms, steady clock): for the benchmarks.
struct TrackTimes {
  double detectMs = 0;     // face detection (acquisition frames only)
  double landmarksMs = 0;  // the 68-point fits, both cameras
  double initMs = 0;       // the initial pose: triangulation + alignment, or the prediction
  double solveMs = 0;      // the method's solve: fused GN, ICP, PnP or the stereo quality pass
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
  // Forget the motion (the next frame acquires).
  void reset() noexcept;

  // The depth term alone from T: point-to-plane ICP of the PHM face against the depth images
  // with projective association (the depth-phm method's solve), for benchmarks against other
  // ICPs. False when it finds no solution.
  bool icp(const CameraInput in[2], Se3& T, int iterations, Quality& q) noexcept {
    core::Mat6 cov;
    return solve(T, false, true, in, q, cov, iterations);
  }
  // The PHM face points and normals (S_head) the depth term uses, and each depth camera's
  // unprojection rays at z = 1 (per pixel, zero where there is none).
  std::span<const Vec3> facePoints() const noexcept { return m_facePoints; }
  std::span<const Vec3> faceNormals() const noexcept { return m_faceNormals; }
  std::span<const Eigen::Vector3f> depthRays(int c) const noexcept { return m_rays[c]; }
  const RigViews& rig() const noexcept { return m_rig; }

  const TrackerConfig& config() const noexcept { return m_config; }
  // The predicted pose at tUs (constant velocity), false when there is none.
  bool predict(std::int64_t tUs, Se3& out) const noexcept;

 private:
  struct Observation {
    int camera = 0;
    std::uint8_t index = 0;
    Vec2 uv;
  };
  bool fitLandmarks(int cam, const CameraInput& in, const Se3* predicted, std::int64_t tUs,
                    std::array<landmarks::Point, 68>& out) noexcept;
  bool initialPose(const Se3* predicted, Se3& T) noexcept;
  // One robust Gauss-Newton; which residuals per flags.
  bool solve(Se3& T, bool useLandmarks, bool useDepth, const CameraInput in[2], Quality& q,
             core::Mat6& cov, int iterations, bool estimateBias = false) noexcept;
  void remember(std::int64_t tUs, const Se3& T) noexcept;

  TrackerConfig m_config;
  RigViews m_rig;
  landmarks::Detector& m_detector;
  std::array<Vec3, 68> m_phmLandmarks{};
  std::array<Vec3, 68> m_model{};  // the landmarks the method aligns to (PHM or generic)
  std::vector<std::uint8_t> m_subset;
  std::vector<Vec3> m_facePoints, m_faceNormals;  // PHM face, subsampled
  std::vector<Eigen::Vector3f> m_rays[2];         // per depth camera: unprojection at z = 1
  std::vector<Observation> m_obs;                 // landmark observations of this frame
  std::vector<Vec3> m_tri, m_triModel;
  std::vector<double> m_triWeight;
  std::array<landmarks::Point, 68> m_points[2]{};
  bool m_have[2] = {false, false};
  // Box calibration: the detector's box relative to the landmarks' bounding box.
  // Defaults: the median over HOG acquisitions on synthetic sessions (updated by each one).
  double m_boxScale = 1.33, m_boxDx = -0.05, m_boxDy = 0.09;
  // The depth bias (mm along the rays) estimated by the fused method: running value and the last
  // frame's estimate.
  static constexpr double kBiasPriorMm = 0.3;
  double m_depthBiasMm = 0.0, m_frameBiasMm = 0.0;
  double m_initMs = 0.0;  // this frame's initialPose() time
  PoseFilter m_filter;
  // Motion memory.
  bool m_hasLast = false, m_hasPrev = false;
  std::int64_t m_lastUs = 0, m_prevUs = 0;
  Se3 m_last, m_prev;
  core::Vec6 m_velocity = core::Vec6::Zero();  // smoothed, S_ref tangent per second
  static constexpr double kMaxExtrapolationS = 0.1;
  // An acquisition that failed only its landmark gate (the landmarks were fitted in the
  // half-resolution frame the detector searched; its depth gates passed) leaves a seed: the next
  // frame fits its landmarks in full-resolution regions around it, then acquires as usual (all
  // gates, no depth-only fallback). Used once, within maxCoastS.
  bool seedAt(std::int64_t tUs, Se3& out) const noexcept;
  bool m_hasSeed = false;
  std::int64_t m_seedUs = 0;
  Se3 m_seed;
};

}  // namespace nasion::track
