// The rig's extrinsic ref_T_sub from synchronous views of a planar board in both color cameras,
// each camera with its factory intrinsics (the exact Azure Kinect lens model, core::project).
//
// Unknowns: ref_T_sub and one board pose ref_T_board per view. Residuals: the reprojection of
// every corner in the master (S_ref) and the subordinate (sub_T_ref * ref_T_board * X). A robust
// (Huber) Levenberg-Marquardt on SE(3) with left perturbations (tracking/core/Lie.hpp), solved
// through the Schur complement on the 6 extrinsic parameters (every view's 6x6 block eliminated),
// from an initial guess by PnP (IPPE on undistorted points) in each camera and the per-view
// candidate that explains all views best. Views whose RMS is far above the others' are rejected
// and the solve repeated; corners beyond 5 robust sigmas are dropped.
//
// Covariance of ref_T_sub: sigma^2 S^-1, S the Schur complement of the Gauss-Newton Hessian,
// sigma^2 the weighted residual variance per degree of freedom; left perturbation in S_ref,
// [rho (mm); phi (rad)] (docs/architecture.md, section 3).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nasion/tracking/calib/Board.hpp"
#include "nasion/tracking/calib/Detect.hpp"
#include "nasion/tracking/core/CameraModel.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::calib {

// One synchronous capture pair: the board's corners in the master [0] and the subordinate [1]
// (either may be empty), and why a camera has none.
struct RigView {
  std::int64_t tUs = 0;  // master device time
  BoardCorners cam[2];
  std::string missing[2];  // e.g. "not found: no DICT_5X5_100 markers"
};

struct RigCalibOptions {
  int minViews = 10;                // synchronous views used, fewer is a refusal
  int minCornersPerCamera = 6;      // per view and camera
  double huberPx = 1.0;             // Huber threshold of the robust cost
  double rejectViewPx = 1.0;        // a view's RMS above max(this, 3 x median) rejects it
  double minDepthSpreadMm = 100.0;  // board distances must span at least this
  double minTiltSpreadDeg = 10.0;   // board normals must span at least this angle
  int maxIterations = 60;
};

enum class RigCalibStatus : std::uint8_t {
  Ok,
  TooFewViews,
  DegenerateCoverage,
  NotConverged,
};
const char* toString(RigCalibStatus s) noexcept;

struct RigViewReport {
  std::int64_t tUs = 0;
  bool used = false;
  std::string reason;  // why not used
  int corners[2] = {0, 0};
  double rmsPx[2] = {0, 0};  // after the solve (used views)
  int outlierCorners = 0;
  core::Se3 ref_T_board;
  double depthMm = 0;  // board centre's z in S_ref
};

struct RigCalibResult {
  RigCalibStatus status = RigCalibStatus::NotConverged;
  std::string message;  // for a refusal: what is wrong and what to do instead
  core::Se3 ref_T_sub;
  core::Mat6 covariance = core::Mat6::Zero();  // [rho mm; phi rad], left perturbation in S_ref
  double sigma[6] = {};                        // sqrt of the diagonal: mm, mm, mm, rad, rad, rad
  double rmsPx = 0;                            // over the used corners of both cameras
  int viewsUsed = 0, iterations = 0;
  double coverage[2] = {0, 0};  // fraction of a 16 x 9 grid of each image with a used corner
  double depthMinMm = 0, depthMaxMm = 0, tiltSpreadDeg = 0;
  std::vector<RigViewReport> views;
  bool ok() const noexcept { return status == RigCalibStatus::Ok; }
};

// intrinsics: [0] master color, [1] subordinate color, in pixels of the recorded mode.
RigCalibResult calibrateRig(const BoardSpec& board, const std::vector<RigView>& views,
                            const core::Intrinsics intrinsics[2], const RigCalibOptions& o = {});

// A board pose from one camera's corners (PnP on undistorted points, then Gauss-Newton on the
// reprojection); false with fewer than 4 corners or when the camera model rejects them.
bool estimateBoardPose(const BoardSpec& board, const BoardCorners& c, const core::Intrinsics& K,
                       core::Se3& cam_T_board, double* rmsPx = nullptr);

}  // namespace nasion::calib
