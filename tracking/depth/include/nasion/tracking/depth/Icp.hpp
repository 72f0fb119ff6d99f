// Point-to-plane ICP of the PHM face against the depth images, as Open3D's RegistrationICP with
// TransformationEstimationPointToPlane and a Huber kernel: criteria in, a result with the
// transform, its covariance, the RMS and inlier fraction and an explicit status out. Unlike
// Open3D's, a failed registration says so in its status rather than returning the identity.
#pragma once

#include "nasion/tracking/depth/PointToPlane.hpp"

namespace nasion::depth {

using IcpCriteria = core::SolveCriteria;

struct IcpResult {
  core::SolveStatus status = core::SolveStatus::TooFewResiduals;
  // The estimate: after the last step when the status succeeded, else where it stopped.
  Se3 ref_T_head;
  // 6x6, [rho (mm); phi (rad)], left perturbation in S_ref (core/Lie.hpp), from the Hessian
  // scaled by chi^2 per dof; 1e6 I (unknown) until the iterations completed.
  core::Mat6 covariance = core::Mat6::Identity() * 1e6;
  // Of the residuals at the last linearisation point (the estimate before the final step).
  double rmsMm = -1;          // inliers' point-to-plane RMS (-1: none)
  double inlierFraction = 0;  // inliers / associated points
  double coverage = 0;        // associated / facing points (PointToPlaneStats::coverage)
  int inliers = 0;
  int iterations = 0;  // steps taken
  bool ok() const noexcept { return core::succeeded(status); }
};

// Gauss-Newton from init, the association redone every iteration (gate per config().gateAt);
// biasMm is the depth bias removed from the readings (not estimated here).
IcpResult icp(const PointToPlaneTerm& term, const DepthImages& depth, const Se3& init,
              const IcpCriteria& criteria, double biasMm = 0.0) noexcept;

}  // namespace nasion::depth
