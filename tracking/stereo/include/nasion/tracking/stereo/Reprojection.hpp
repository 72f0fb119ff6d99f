// The landmark reprojection residual: the residual block of PnP and of the fused solve's
// landmark term. Header-only: it runs once per landmark observation and Gauss-Newton iteration.
#pragma once

#include "nasion/tracking/core/View.hpp"

namespace nasion::stereo {

using core::Se3;
using core::Vec2;
using core::Vec3;
using core::View;
using Mat26 = Eigen::Matrix<double, 2, 6>;

// r = project(view, pRef) - uv (px): a point pRef (S_ref, at the current pose) observed at pixel
// uv. J, if given, is dr/d(rho, phi) for pRef = Exp(delta) pRef, the left perturbation of the
// pose in S_ref (core/Lie.hpp): J = dproj/dp * cam_R_ref * [I, -hat(pRef)]. False when pRef does
// not project (behind the camera or outside the lens model's radius).
inline bool reprojectionResidual(const View& view, const Vec3& pRef, const Vec2& uv, Vec2& r,
                                 Mat26* J = nullptr) noexcept {
  Vec2 projected;
  core::Mat23 Jp;
  if (!core::project(view.K, view.cam_T_ref * pRef, projected, J != nullptr ? &Jp : nullptr))
    return false;
  if (J != nullptr) {
    core::Mat36 dp;
    dp << core::Mat3::Identity(), -core::hat(pRef);
    *J = Jp * view.cam_T_ref.rotationMatrix() * dp;
  }
  r = projected - uv;
  return true;
}

}  // namespace nasion::stereo
