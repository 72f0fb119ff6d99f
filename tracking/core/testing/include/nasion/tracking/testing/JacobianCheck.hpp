// Shared property-test helpers (nasion::tracking_testing): random rigid transforms and numerical
// Jacobians. Every analytic Jacobian in tracking/ (core's Lie and camera functions, the residuals
// of stereo, depth and fusion) is checked against numericJacobian() (central differences in the
// tangent space), as manif's common_tester does.
#pragma once

#include <gtest/gtest.h>

#include <random>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core::test {

inline std::mt19937_64& rng() {
  static std::mt19937_64 g(20261213);
  return g;
}

inline double uniform(double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng());
}

// The draws are sequenced statements: a function's arguments (and the operands of `*`) are
// evaluated in an unspecified order (gcc: the last first; clang: the first first), which made the
// "same" random values differ between the gcc and the clang builds. The order below is gcc's.
inline Vec3 randomUnitVector() {
  std::normal_distribution<double> n;
  const double z = n(rng()), y = n(rng()), x = n(rng());
  return Vec3(x, y, z).normalized();
}

// A random rotation vector with angle in [0, maxAngle).
inline Vec3 randomRotationVector(double maxAngle = 3.14159) {
  const double angle = uniform(0.0, maxAngle);
  return randomUnitVector() * angle;
}

inline Se3 randomSe3(double maxTranslationMm = 1000.0, double maxAngle = 3.14159) {
  const Quat q = expSo3(randomRotationVector(maxAngle));
  const double d = uniform(0, maxTranslationMm);
  return {q, randomUnitVector() * d};
}

// d f / d x at x = 0 by central differences; f maps R^N -> R^M.
template <int M, int N, class F>
Eigen::Matrix<double, M, N> numericJacobian(F&& f, double h = 1e-6) {
  Eigen::Matrix<double, M, N> J;
  for (int i = 0; i < N; ++i) {
    Eigen::Matrix<double, N, 1> d = Eigen::Matrix<double, N, 1>::Zero();
    d(i) = h;
    J.col(i) = (f(d) - f(-d)) / (2.0 * h);
  }
  return J;
}

template <class A, class B>
::testing::AssertionResult matricesNear(const A& a, const B& b, double tol) {
  const double err = (a - b).cwiseAbs().maxCoeff();
  const double scale = std::max(1.0, b.cwiseAbs().maxCoeff());
  if (err <= tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max |a - b| = " << err << " > " << tol << " * " << scale << "\na =\n"
         << a << "\nb =\n"
         << b;
}

inline ::testing::AssertionResult posesNear(const Se3& a, const Se3& b, double tolMm,
                                            double tolRad) {
  const double dt = (a.translation() - b.translation()).norm();
  const double dr = logSo3(a.rotation().conjugate() * b.rotation()).norm();
  if (dt <= tolMm && dr <= tolRad) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "translation differs by " << dt << " mm, rotation by " << dr << " rad";
}

}  // namespace nasion::core::test
