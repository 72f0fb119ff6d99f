// The Azure Kinect lens model, as the Azure Kinect SDK implements it
// (microsoft/Azure-Kinect-Sensor-SDK, src/transformation/intrinsic_transformation.c), in double
// precision (the SDK computes in float32).
//
// Brown-Conrady with a rational radial term (k1..k6) and two tangential terms; with
// (x, y) = (X/Z, Y/Z) - (codx, cody), r2 = x^2 + y^2:
//   d  = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
//   xd = x d + (r2 + 2 x^2) p2 + 2 x y p1
//   yd = y d + (r2 + 2 y^2) p1 + 2 x y p2
//   u  = (xd + codx) fx + cx,   v = (yd + cody) fy + cy
// This is OpenCV's rational model with distCoeffs = (k1, k2, p1, p2, k3, k4, k5, k6) when
// codx = cody = 0 (always so for Brown-Conrady). The deprecated Rational6KT model of early
// devices drops the factor 2 on the x y p terms.
// Validity (as the SDK): a point with Z <= 0, or with r2 > metricRadius^2, does not project.
// Pixel coordinates are OpenCV's: (0, 0) is the centre of the top-left pixel.
#pragma once

#include <array>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;
using Mat23 = Eigen::Matrix<double, 2, 3>;

enum class LensModel { BrownConrady, Rational6kt };

// Intrinsics of one camera. Pixel units for a specific mode once converted by
// modeIntrinsics(); normalised (unit-sized image, 0-cornered) as stored in calibration.json.
// Field order is the SDK's parameter order; note p2 before p1.
struct Intrinsics {
  double cx = 0, cy = 0, fx = 0, fy = 0;
  double k1 = 0, k2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0;
  double codx = 0, cody = 0;
  double p2 = 0, p1 = 0;
  double metricRadius = 1.7;  // in normalised image coordinates; the SDK's default is 1.7
  int width = 0, height = 0;  // image size in pixels (or the raw sensor size when normalised)
  LensModel model = LensModel::BrownConrady;

  // The 14 parameters in the SDK's order: cx cy fx fy k1..k6 codx cody p2 p1.
  std::array<double, 14> sdkParameters() const noexcept;
};

// Distorts and scales a normalised point (X/Z, Y/Z). Returns false if outside the metric radius.
// J, if given, is d(uv)/d(xy), 2x2.
bool projectNormalized(const Intrinsics& K, const Vec2& xy, Vec2& uv, Mat2* J = nullptr) noexcept;

// Projects a 3D point (camera frame, any unit). Returns false if Z <= 0 or outside the metric
// radius. J, if given, is d(uv)/d(p), 2x3.
bool project(const Intrinsics& K, const Vec3& p, Vec2& uv, Mat23* J = nullptr) noexcept;

// Inverts projectNormalized by Gauss-Newton (Newton's method on the square 2x2 system) with the
// analytic Jacobian, from the SDK's closed-form initial guess; at most 20 iterations, stopping when
// the error stops decreasing. Returns false when the residual exceeds 1e-6 px^2, when an iterate
// leaves the metric radius, or when the Jacobian is singular.
bool unprojectNormalized(const Intrinsics& K, const Vec2& uv, Vec2& xy) noexcept;

// The 3D point at depth Z (the same unit as depth, usually mm) that projects to uv.
// Returns false for depth <= 0 or when unprojectNormalized fails.
bool unproject(const Intrinsics& K, const Vec2& uv, double depth, Vec3& p) noexcept;

inline constexpr int kUnprojectMaxIterations = 20;
inline constexpr double kUnprojectMaxResidualPx2 = 1e-6;

}  // namespace nasion::core
