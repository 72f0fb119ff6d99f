#include "nasion/tracking/core/GaussNewton.hpp"

#include <Eigen/Dense>

#include <algorithm>

namespace nasion::core {

const char* toString(SolveStatus s) noexcept {
  switch (s) {
    case SolveStatus::Converged:
      return "converged";
    case SolveStatus::MaxIterations:
      return "max-iterations";
    case SolveStatus::TooFewResiduals:
      return "too-few-residuals";
    case SolveStatus::SingularSystem:
      return "singular-system";
    case SolveStatus::SingularCovariance:
      return "singular-covariance";
  }
  return "?";
}

bool gaussNewtonStep(const NormalEquations& ne, bool withExtra, Vec7& step) noexcept {
  if (withExtra) {
    const Eigen::LDLT<Mat7> ldlt(ne.H);
    if (ldlt.info() != Eigen::Success) return false;
    step = -ldlt.solve(ne.g);
    return step.allFinite();
  }
  const Eigen::LDLT<Mat6> ldlt(ne.H.topLeftCorner<6, 6>());
  if (ldlt.info() != Eigen::Success) return false;
  const Vec6 d = -ldlt.solve(ne.g.head<6>());
  step << d, 0.0;
  return d.allFinite();
}

Mat6 poseCovariance(const NormalEquations& ne, bool withExtra) noexcept {
  const double scale = std::max(1.0, ne.chi2 / std::max(1, ne.residuals - 6));
  if (withExtra) return ne.H.inverse().topLeftCorner<6, 6>() * scale;
  return ne.H.topLeftCorner<6, 6>().inverse() * scale;
}

}  // namespace nasion::core
