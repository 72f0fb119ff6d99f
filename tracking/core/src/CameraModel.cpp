// The Azure Kinect SDK's lens model; see CameraModel.hpp. Mirrors transformation_project_internal
// and transformation_iterative_unproject of the SDK's intrinsic_transformation.c.
#include "nasion/tracking/core/CameraModel.hpp"

#include <cmath>
#include <limits>

namespace nasion::core {

std::array<double, 14> Intrinsics::sdkParameters() const noexcept {
  return {cx, cy, fx, fy, k1, k2, k3, k4, k5, k6, codx, cody, p2, p1};
}

bool projectNormalized(const Intrinsics& K, const Vec2& xy, Vec2& uv, Mat2* J) noexcept {
  const double xp = xy.x() - K.codx;
  const double yp = xy.y() - K.cody;
  const double xp2 = xp * xp;
  const double yp2 = yp * yp;
  const double xyp = xp * yp;
  const double rs = xp2 + yp2;
  if (!(rs <= K.metricRadius * K.metricRadius)) return false;  // also rejects NaN

  const double rss = rs * rs;
  const double rsc = rss * rs;
  const double a = 1.0 + K.k1 * rs + K.k2 * rss + K.k3 * rsc;
  const double b = 1.0 + K.k4 * rs + K.k5 * rss + K.k6 * rsc;
  const double bi = b != 0.0 ? 1.0 / b : 1.0;  // as the SDK
  const double d = a * bi;

  // Brown-Conrady doubles the x y p terms; Rational6KT does not.
  const double t = K.model == LensModel::BrownConrady ? 2.0 : 1.0;
  const double xpd = xp * d + (rs + 2.0 * xp2) * K.p2 + t * xyp * K.p1;
  const double ypd = yp * d + (rs + 2.0 * yp2) * K.p1 + t * xyp * K.p2;
  uv.x() = (xpd + K.codx) * K.fx + K.cx;
  uv.y() = (ypd + K.cody) * K.fy + K.cy;

  if (J != nullptr) {
    const double dadrs = K.k1 + 2.0 * K.k2 * rs + 3.0 * K.k3 * rss;
    const double dbdrs = K.k4 + 2.0 * K.k5 * rs + 3.0 * K.k6 * rss;
    const double dddrs = (dadrs * b - a * dbdrs) * bi * bi;
    const double dddrs2 = 2.0 * dddrs;  // dd/dxp = 2 xp dd/drs
    (*J)(0, 0) = K.fx * (d + xp * xp * dddrs2 + 6.0 * xp * K.p2 + t * yp * K.p1);
    (*J)(0, 1) = K.fx * (xp * yp * dddrs2 + 2.0 * yp * K.p2 + t * xp * K.p1);
    (*J)(1, 0) = K.fy * (xp * yp * dddrs2 + 2.0 * xp * K.p1 + t * yp * K.p2);
    (*J)(1, 1) = K.fy * (d + yp * yp * dddrs2 + 6.0 * yp * K.p1 + t * xp * K.p2);
  }
  return true;
}

bool project(const Intrinsics& K, const Vec3& p, Vec2& uv, Mat23* J) noexcept {
  if (!(p.z() > 0.0)) return false;
  const double iz = 1.0 / p.z();
  const Vec2 xy(p.x() * iz, p.y() * iz);
  Mat2 Jxy;
  if (!projectNormalized(K, xy, uv, J != nullptr ? &Jxy : nullptr)) return false;
  if (J != nullptr) {
    Mat23 dxy;                     // d(xy)/d(p)
    dxy << iz, 0.0, -xy.x() * iz,  //
        0.0, iz, -xy.y() * iz;
    *J = Jxy * dxy;
  }
  return true;
}

bool unprojectNormalized(const Intrinsics& K, const Vec2& uv, Vec2& xy) noexcept {
  // Closed-form initial guess: undo the radial term, then approximately the tangential one.
  // (The SDK's guess has a typo in the y tangential term, (xx + 3 xx) p1; we use the intended
  // (xx + 3 yy) p1. Only the starting point differs; the iteration converges to the same root.)
  const double xpd = (uv.x() - K.cx) / K.fx - K.codx;
  const double ypd = (uv.y() - K.cy) / K.fy - K.cody;
  const double rs = xpd * xpd + ypd * ypd;
  const double rss = rs * rs;
  const double rsc = rss * rs;
  const double a = 1.0 + K.k1 * rs + K.k2 * rss + K.k3 * rsc;
  const double b = 1.0 + K.k4 * rs + K.k5 * rss + K.k6 * rsc;
  const double ai = a != 0.0 ? 1.0 / a : 1.0;
  const double di = ai * b;
  double x = xpd * di;
  double y = ypd * di;
  const double twoXy = 2.0 * x * y;
  const double xx = x * x;
  const double yy = y * y;
  x -= (yy + 3.0 * xx) * K.p2 + twoXy * K.p1;
  y -= (xx + 3.0 * yy) * K.p1 + twoXy * K.p2;
  Vec2 cur(x + K.codx, y + K.cody);

  Vec2 best = cur;
  double bestErr = std::numeric_limits<double>::max();
  for (int pass = 0; pass < kUnprojectMaxIterations; ++pass) {
    Vec2 p;
    Mat2 J;
    if (!projectNormalized(K, cur, p, &J)) return false;
    const Vec2 e = uv - p;
    const double err = e.squaredNorm();
    if (!(err < bestErr)) break;  // no progress: keep the best iterate
    bestErr = err;
    best = cur;
    if (pass + 1 == kUnprojectMaxIterations || bestErr < 1e-30) break;
    const double det = J.determinant();
    if (det == 0.0 || !std::isfinite(det)) break;
    Mat2 Ji;
    Ji << J(1, 1), -J(0, 1), -J(1, 0), J(0, 0);
    cur += (Ji / det) * e;
  }
  xy = best;
  return bestErr <= kUnprojectMaxResidualPx2;
}

bool unproject(const Intrinsics& K, const Vec2& uv, double depth, Vec3& p) noexcept {
  if (!(depth > 0.0)) return false;
  Vec2 xy;
  if (!unprojectNormalized(K, uv, xy)) return false;
  p = Vec3(xy.x() * depth, xy.y() * depth, depth);
  return true;
}

}  // namespace nasion::core
