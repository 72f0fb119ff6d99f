#include "nasion/tracking/depth/Icp.hpp"

namespace nasion::depth {

IcpResult icp(const PointToPlaneTerm& term, const DepthImages& depth, const Se3& init,
              const IcpCriteria& criteria, double biasMm) noexcept {
  IcpResult r;
  r.ref_T_head = init;
  core::NormalEquations ne;
  bool converged = false;
  for (int it = 0; it < criteria.maxIterations && !converged; ++it) {
    ne.clear();
    PointToPlaneStats s;
    term.accumulate(depth, r.ref_T_head, biasMm, term.config().gateAt(it), ne, s);
    r.rmsMm = s.rmsMm();
    r.inlierFraction = s.inlierFraction();
    r.coverage = s.coverage();
    r.inliers = s.inliers;
    core::Vec7 step;
    if (!stepPose(ne, r.ref_T_head, step, r.status)) return r;
    ++r.iterations;
    converged =
        core::stepConverged(step, criteria.relativeTranslationMm, criteria.relativeRotationRad);
  }
  r.covariance = core::poseCovariance(ne, false);
  r.status = !r.covariance.allFinite()
                 ? core::SolveStatus::SingularCovariance
                 : (converged ? core::SolveStatus::Converged : core::SolveStatus::MaxIterations);
  return r;
}

}  // namespace nasion::depth
