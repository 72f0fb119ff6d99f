// nasion's fused estimator: one robust Gauss-Newton on SE(3) over residual blocks, the landmark
// reprojections in both color cameras (LandmarkTerm), the point-to-plane residuals of the PHM
// face in both depth images (depth::PointToPlaneTerm) and, when both are there, the
// time-of-flight depth bias as a 7th parameter with its prior (BiasPrior). The same blocks,
// alone, give the landmark-only pass and the depth-only registration. Pure; every buffer is sized
// at construction; the solves allocate nothing.
#pragma once

#include <span>

#include "nasion/tracking/depth/Icp.hpp"
#include "nasion/tracking/fusion/BiasPrior.hpp"
#include "nasion/tracking/fusion/LandmarkTerm.hpp"

namespace nasion::fusion {

struct FusionConfig {
  double landmarkSigmaPx = 3.0;  // landmark noise, full-resolution pixels
  double landmarkHuberPx = 3.0;
  double biasPriorSigmaMm = 0.3;  // how far one frame's bias may move from the running estimate
  depth::PointToPlaneConfig depth;
  core::SolveCriteria criteria;
};

// What a pose was computed from and how well it fits.
struct Quality {
  double reprojRmsPx = -1;   // landmarks, both cameras (-1: not used)
  double icpRmsMm = -1;      // depth inliers (-1: not used)
  double inlierRatio = 0;    // depth inliers / associated points
  double depthCoverage = 0;  // associated / facing points: how much of the face depth measured
  int landmarks = 0;         // landmark observations used
  int depthPoints = 0;       // depth inliers used
};

struct SolveResult {
  core::SolveStatus status = core::SolveStatus::TooFewResiduals;
  // After the last step when the status succeeded, else where the solve stopped.
  Se3 ref_T_head;
  // 6x6 in S_ref, [rho (mm); phi (rad)], left perturbation; the bias marginalised. 1e6 I
  // (unknown) until the iterations completed.
  core::Mat6 covariance = core::Mat6::Identity() * 1e6;
  // Of the residuals at the last linearisation point (the estimate before the final step).
  Quality quality;
  double depthBiasMm = 0;  // the bias estimated (solveFused with both terms), else the one applied
  int iterations = 0;
  bool ok() const noexcept { return core::succeeded(status); }
};

class FusedSolver {
 public:
  // model: the landmarks the observations are of (the PHM's, or a generic face), S_head mm;
  // phm: the face whose points the depth term uses.
  FusedSolver(const FusionConfig& config, const View color[2], const View depth[2],
              const std::array<Vec3, kModelLandmarks>& model, const phm::HeadModel& phm);

  // Landmarks and depth together from init, criteria.maxIterations at most. With both, the depth
  // bias is estimated too, its prior centred on biasPriorMm; with no observations this is
  // solveDepthOnly (biasPriorMm applied), with no depth image solveLandmarksOnly (either with
  // criteria.maxIterations).
  SolveResult solveFused(const Se3& init, std::span<const LandmarkObservation> observations,
                         const depth::DepthImages& depth, double biasPriorMm) const noexcept;
  // The landmark term alone (maxIterations 1: the quality and covariance of a pose found
  // otherwise, e.g. by stereo alignment or PnP, and one step from it).
  SolveResult solveLandmarksOnly(const Se3& init, std::span<const LandmarkObservation> observations,
                                 int maxIterations) const noexcept;
  // The depth term alone: point-to-plane ICP (depth/Icp.hpp) with the depth bias biasMm applied.
  SolveResult solveDepthOnly(const Se3& init, const depth::DepthImages& depth, double biasMm,
                             int maxIterations) const noexcept;

  const depth::PointToPlaneTerm& depthTerm() const noexcept { return m_depth; }
  const FusionConfig& config() const noexcept { return m_config; }

 private:
  // The landmark term, with the depth term when depth != nullptr; the bias estimated when
  // estimateBias (else biasMm applied).
  SolveResult gaussNewton(const Se3& init, std::span<const LandmarkObservation> observations,
                          const depth::DepthImages* depth, double biasMm, bool estimateBias,
                          int maxIterations) const noexcept;

  FusionConfig m_config;
  LandmarkTerm m_landmarks;
  depth::PointToPlaneTerm m_depth;
};

}  // namespace nasion::fusion
