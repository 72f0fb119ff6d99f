#include "Gates.hpp"

namespace nasion::track {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

bool failsLandmarkGate(const TrackerConfig& c, const Quality& q) noexcept {
  return q.reprojRmsPx >= 0 && q.reprojRmsPx > c.maxReprojRmsPx;
}

const char* failedGate(const TrackerConfig& c, const Quality& q, double sigmaMm, bool allGates,
                       const Se3& ref_T_head, const Se3* predicted) noexcept {
  if (failsLandmarkGate(c, q)) return "landmark reprojection";
  if (q.icpRmsMm >= 0 && q.icpRmsMm > c.maxIcpRmsMm) return "depth residual";
  if (q.icpRmsMm >= 0 && q.inlierRatio < c.minInlierRatio) return "depth inliers";
  if (allGates && !(sigmaMm <= c.maxSigmaMm)) return "uncertainty";
  if (allGates && predicted != nullptr) {
    const core::Vec6 jump = (ref_T_head * predicted->inverse()).log();
    if (jump.head<3>().norm() > c.maxJumpMm || jump.tail<3>().norm() * 180 / kPi > c.maxJumpDeg)
      return "jump from the prediction";
  }
  return "";
}

bool passesFallbackGates(const TrackerConfig& c, const fusion::SolveResult& d) noexcept {
  return d.ok() && d.quality.icpRmsMm <= c.fallbackMaxIcpRmsMm &&
         d.quality.inlierRatio >= c.fallbackMinInlierRatio &&
         positionSigmaMm(d.covariance, d.ref_T_head) <= c.fallbackMaxSigmaMm;
}

bool failedOnlyLandmarkGate(const TrackerConfig& c, const Quality& q, double sigmaMm) noexcept {
  return q.icpRmsMm >= 0 && q.reprojRmsPx > c.maxReprojRmsPx && q.icpRmsMm <= c.maxIcpRmsMm &&
         q.inlierRatio >= c.minInlierRatio && sigmaMm <= c.maxSigmaMm;
}

}  // namespace nasion::track
