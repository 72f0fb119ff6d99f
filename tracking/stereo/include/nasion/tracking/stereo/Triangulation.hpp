// Triangulation of landmark pairs, and the study's stereo method built on it. Pure,
// allocation-free (fixed-size Eigen types and caller-owned spans).
#pragma once

#include <span>

#include "nasion/tracking/core/View.hpp"

namespace nasion::stereo {

using core::Se3;
using core::Vec2;
using core::Vec3;
using core::View;

// Triangulates one landmark seen in two views: linear DLT on the undistorted normalised points
// (SVD of the 4x4 system), then Gauss-Newton on the reprojection error in both images. cov is the
// 3x3 covariance of the point (mm^2) for pixel noise sigmaPx, from the Gauss-Newton Hessian.
// Returns false when a point does not undistort or the result is behind a camera.
bool triangulate(const View& a, const Vec2& uvA, const View& b, const Vec2& uvB, double sigmaPx,
                 Vec3& point, core::Mat3* cov = nullptr) noexcept;

// The most landmark pairs alignToLandmarkPairs takes.
inline constexpr std::size_t kMaxLandmarkPairs = 128;

// The study's stereo method: landmark i seen at uvA[i] in a and uvB[i] in b is triangulated
// (pairs that do not triangulate are skipped), then model[i] (S_head) is aligned to the points by
// alignRigid (RigidAlignment.hpp, Cauchy scale cauchyMm), each weighted by the inverse mean
// variance of its triangulation (pixel noise sigmaPx). Writes ref_T_head and returns the
// alignment's inlier RMS (mm), or a negative value when fewer than 3 pairs triangulate (or more
// than kMaxLandmarkPairs are given).
double alignToLandmarkPairs(const View& a, std::span<const Vec2> uvA, const View& b,
                            std::span<const Vec2> uvB, std::span<const Vec3> model, double sigmaPx,
                            double cauchyMm, Se3& ref_T_head) noexcept;

}  // namespace nasion::stereo
