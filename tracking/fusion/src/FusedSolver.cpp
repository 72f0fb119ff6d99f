#include "nasion/tracking/fusion/FusedSolver.hpp"

namespace nasion::fusion {

namespace {
Quality qualityOf(const LandmarkStats& l, const depth::PointToPlaneStats& d) noexcept {
  Quality q;
  q.reprojRmsPx = l.rmsPx();
  q.icpRmsMm = d.rmsMm();
  q.inlierRatio = d.inlierFraction();
  q.depthCoverage = d.coverage();
  q.landmarks = l.used;
  q.depthPoints = d.inliers;
  return q;
}
}  // namespace

FusedSolver::FusedSolver(const FusionConfig& config, const View color[2], const View depth[2],
                         const std::array<Vec3, kModelLandmarks>& model, const phm::HeadModel& phm)
    : m_config(config),
      m_landmarks(color, model, config.landmarkSigmaPx, config.landmarkHuberPx),
      m_depth(phm, depth, config.depth) {}

SolveResult FusedSolver::solveFused(const Se3& init,
                                    std::span<const LandmarkObservation> observations,
                                    const depth::DepthImages& depth,
                                    double biasPriorMm) const noexcept {
  if (observations.empty())
    return solveDepthOnly(init, depth, biasPriorMm, m_config.criteria.maxIterations);
  const bool withDepth = depth.any();
  return gaussNewton(init, observations, withDepth ? &depth : nullptr, biasPriorMm, withDepth,
                     m_config.criteria.maxIterations);
}

SolveResult FusedSolver::solveLandmarksOnly(const Se3& init,
                                            std::span<const LandmarkObservation> observations,
                                            int maxIterations) const noexcept {
  return gaussNewton(init, observations, nullptr, 0.0, false, maxIterations);
}

SolveResult FusedSolver::solveDepthOnly(const Se3& init, const depth::DepthImages& depth,
                                        double biasMm, int maxIterations) const noexcept {
  core::SolveCriteria criteria = m_config.criteria;
  criteria.maxIterations = maxIterations;
  const depth::IcpResult icp = depth::icp(m_depth, depth, init, criteria, biasMm);
  SolveResult r;
  r.status = icp.status;
  r.ref_T_head = icp.ref_T_head;
  r.covariance = icp.covariance;
  r.quality.icpRmsMm = icp.rmsMm;
  r.quality.inlierRatio = icp.inlierFraction;
  r.quality.depthCoverage = icp.coverage;
  r.quality.depthPoints = icp.inliers;
  r.depthBiasMm = biasMm;
  r.iterations = icp.iterations;
  return r;
}

SolveResult FusedSolver::gaussNewton(const Se3& init,
                                     std::span<const LandmarkObservation> observations,
                                     const depth::DepthImages* depth, double biasMm,
                                     bool estimateBias, int maxIterations) const noexcept {
  SolveResult r;
  r.ref_T_head = init;
  r.depthBiasMm = biasMm;
  const BiasPrior prior{biasMm, m_config.biasPriorSigmaMm};
  double b = biasMm;
  core::NormalEquations ne;
  bool converged = false;
  for (int it = 0; it < maxIterations && !converged; ++it) {
    ne.clear();
    LandmarkStats ls;
    depth::PointToPlaneStats ds;
    m_landmarks.accumulate(observations, r.ref_T_head, ne, ls);
    if (depth != nullptr)
      m_depth.accumulate(*depth, r.ref_T_head, b, m_config.depth.gateAt(it), ne, ds);
    r.quality = qualityOf(ls, ds);
    if (ne.residuals < 6) {
      r.status = core::SolveStatus::TooFewResiduals;
      return r;
    }
    if (estimateBias) prior.accumulate(b, ne);
    core::Vec7 step;
    if (!core::gaussNewtonStep(ne, estimateBias, step)) {
      r.status = core::SolveStatus::SingularSystem;
      return r;
    }
    r.ref_T_head = Se3::exp(step.head<6>()) * r.ref_T_head;
    if (estimateBias) b += step(6);
    ++r.iterations;
    converged = core::stepConverged(step, m_config.criteria.relativeTranslationMm,
                                    m_config.criteria.relativeRotationRad);
  }
  r.covariance = core::poseCovariance(ne, estimateBias);
  if (estimateBias) r.depthBiasMm = b;
  r.status = !r.covariance.allFinite()
                 ? core::SolveStatus::SingularCovariance
                 : (converged ? core::SolveStatus::Converged : core::SolveStatus::MaxIterations);
  return r;
}

}  // namespace nasion::fusion
