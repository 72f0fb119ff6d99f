// Robust rigid alignment of corresponding 3D points. Pure, allocation-free.
#pragma once

#include <span>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::stereo {

// The most points alignRigid takes.
inline constexpr std::size_t kMaxAlignedPoints = 128;

// Weighted rigid alignment dst ~ T src (Kabsch/Umeyama without scale), with iteratively
// re-weighted robust (Cauchy, scale c mm) weights; weights[i] are the prior weights (e.g. inverse
// variances), and are overwritten with the final robust weights. Returns the RMS residual (mm) of
// the inliers (robust weight > 0.5), or a negative value when fewer than 3 points are usable (or
// more than kMaxAlignedPoints are given).
double alignRigid(std::span<const core::Vec3> src, std::span<const core::Vec3> dst,
                  std::span<double> weights, double cauchyMm, core::Se3& dst_T_src,
                  int iterations = 10) noexcept;

}  // namespace nasion::stereo
