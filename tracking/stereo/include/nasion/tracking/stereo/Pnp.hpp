// Perspective-n-point: the monocular methods' estimator. It lives with the stereo estimators
// because it works on the same landmarks and views, with the same reprojection residual
// (Reprojection.hpp). Pure, allocation-free.
#pragma once

#include <span>

#include "nasion/tracking/core/View.hpp"

namespace nasion::stereo {

// Perspective-n-point by robust (Huber) Gauss-Newton on SE(3) from an initial guess: model points
// (head frame) observed at pixels in one view. Returns the reprojection RMS (px) of the inliers
// (within 2 huberPx), or a negative value on failure (too few points, a point behind the camera,
// no finite step).
double solvePnp(const core::View& view, std::span<const core::Vec3> model,
                std::span<const core::Vec2> pixels, double huberPx, core::Se3& ref_T_head,
                int iterations = 20) noexcept;

}  // namespace nasion::stereo
