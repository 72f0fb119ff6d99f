// The pieces every robust Gauss-Newton on SE(3) in tracking/ shares: the normal equations the
// residual blocks add to, the Huber weight, the step and the pose covariance.
//
// Parameters: the pose's left perturbation [rho (mm); phi (rad)] in S_ref (core/Lie.hpp), and one
// more scalar at index 6 that a block may fill (the fused tracker's depth bias, mm); a solve that
// does not estimate it uses the 6x6 pose block alone. Residual blocks add to H, g, chi2 and the
// residual count in turn, so the sums come out the same whichever blocks take part.
#pragma once

#include <Eigen/Core>

#include <cstdint>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

using Mat7 = Eigen::Matrix<double, 7, 7>;
using Vec7 = Eigen::Matrix<double, 7, 1>;

// When an iterative solve stops (Open3D's ICPConvergenceCriteria, with the step as the change).
struct SolveCriteria {
  int maxIterations = 8;
  // Converged when one iteration moves the pose by less than both.
  double relativeTranslationMm = 1e-3;
  double relativeRotationRad = 1e-6;
};

// How a solve ended. Only Converged and MaxIterations leave a pose to use; the others say why
// there is none (a failed solve never reports the identity, or its start, as a result).
enum class SolveStatus : std::uint8_t {
  Converged,           // the last step was below the criteria's limits
  MaxIterations,       // stopped at maxIterations; the pose is the last iterate
  TooFewResiduals,     // fewer than 6 residuals: the pose is not observable
  SingularSystem,      // H not positive definite, or a step that is not finite
  SingularCovariance,  // converged, but the covariance is not finite
};
const char* toString(SolveStatus s) noexcept;
inline bool succeeded(SolveStatus s) noexcept {
  return s == SolveStatus::Converged || s == SolveStatus::MaxIterations;
}

struct NormalEquations {
  Mat7 H = Mat7::Zero();  // sum of w J^T J
  Vec7 g = Vec7::Zero();  // sum of w J^T r
  double chi2 = 0;        // sum of w r^2
  int residuals = 0;      // scalar residuals (a pixel residual counts 2)

  void clear() noexcept {
    H.setZero();
    g.setZero();
    chi2 = 0;
    residuals = 0;
  }
};

// Huber's weight for a residual of magnitude absResidual >= 0: 1 inside k, k / |r| beyond.
inline double huberWeight(double absResidual, double k) noexcept {
  return absResidual <= k ? 1.0 : k / absResidual;
}

// The Gauss-Newton step -H^-1 g: over the pose alone (step(6) = 0), or over the pose and the 7th
// parameter when withExtra. False when H is not positive definite or the step is not finite.
bool gaussNewtonStep(const NormalEquations& ne, bool withExtra, Vec7& step) noexcept;

// True when a step moves the pose by less than both limits (mm, rad).
inline bool stepConverged(const Vec7& step, double translationMm, double rotationRad) noexcept {
  return step.head<3>().norm() < translationMm && step.segment<3>(3).norm() < rotationRad;
}

// The pose's covariance from H (the 7th parameter marginalised when withExtra), scaled by the
// residuals' chi^2 per degree of freedom when that exceeds 1 (correlated errors make the raw
// Hessian optimistic). Not finite when H is singular.
Mat6 poseCovariance(const NormalEquations& ne, bool withExtra) noexcept;

}  // namespace nasion::core
