#include "nasion/tracking/stereo/RigidAlignment.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace nasion::stereo {

using core::Se3;
using core::Vec3;

double alignRigid(std::span<const Vec3> src, std::span<const Vec3> dst, std::span<double> weights,
                  double cauchyMm, Se3& dst_T_src, int iterations) noexcept {
  const std::size_t n = std::min({src.size(), dst.size(), weights.size()});
  if (n < 3) return -1;
  // The prior weights are copied; the robust weights multiply them.
  if (n > kMaxAlignedPoints) return -1;
  double prior[kMaxAlignedPoints], robust[kMaxAlignedPoints];
  for (std::size_t i = 0; i < n; ++i) {
    prior[i] = weights[i];
    robust[i] = 1.0;
  }
  double rms = -1;
  for (int it = 0; it < iterations; ++it) {
    double wsum = 0;
    Vec3 cs = Vec3::Zero(), cd = Vec3::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const double w = prior[i] * robust[i];
      wsum += w;
      cs += w * src[i];
      cd += w * dst[i];
    }
    if (wsum <= 0) return -1;
    cs /= wsum;
    cd /= wsum;
    core::Mat3 C = core::Mat3::Zero();
    for (std::size_t i = 0; i < n; ++i)
      C += prior[i] * robust[i] * (dst[i] - cd) * (src[i] - cs).transpose();
    const Eigen::JacobiSVD<core::Mat3> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
    core::Mat3 S = core::Mat3::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) S(2, 2) = -1;
    const core::Mat3 R = svd.matrixU() * S * svd.matrixV().transpose();
    dst_T_src = Se3(R, cd - R * cs);
    // Cauchy weights on the residuals.
    double se = 0;
    int inl = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = (dst_T_src * src[i] - dst[i]).norm();
      robust[i] = 1.0 / (1.0 + (e / cauchyMm) * (e / cauchyMm));
      if (robust[i] > 0.5) {
        se += e * e;
        ++inl;
      }
    }
    rms = inl >= 3 ? std::sqrt(se / inl) : -1;
  }
  for (std::size_t i = 0; i < n; ++i) weights[i] = robust[i];
  return rms;
}

}  // namespace nasion::stereo
