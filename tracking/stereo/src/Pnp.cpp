#include "nasion/tracking/stereo/Pnp.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "nasion/tracking/core/GaussNewton.hpp"
#include "nasion/tracking/stereo/Reprojection.hpp"

namespace nasion::stereo {

double solvePnp(const View& view, std::span<const Vec3> model, std::span<const Vec2> pixels,
                double huberPx, Se3& ref_T_head, int iterations) noexcept {
  const std::size_t n = std::min(model.size(), pixels.size());
  if (n < 4) return -1;
  double rms = -1;
  for (int it = 0; it < iterations; ++it) {
    core::Mat6 H = core::Mat6::Zero();
    core::Vec6 g = core::Vec6::Zero();
    double se = 0;
    int inl = 0;
    for (std::size_t i = 0; i < n; ++i) {
      Vec2 r;
      Mat26 Ji;
      if (!reprojectionResidual(view, ref_T_head * model[i], pixels[i], r, &Ji)) return -1;
      const double e = r.norm();
      const double w = core::huberWeight(e, huberPx);
      H += w * Ji.transpose() * Ji;
      g += w * Ji.transpose() * r;
      if (e <= 2 * huberPx) {
        se += e * e;
        ++inl;
      }
    }
    const core::Vec6 d = -H.ldlt().solve(g);
    if (!d.allFinite()) return -1;
    ref_T_head = Se3::exp(d) * ref_T_head;
    rms = inl > 0 ? std::sqrt(se / inl) : -1;
    if (d.head<3>().norm() < 1e-4 && d.tail<3>().norm() < 1e-7) break;
  }
  return rms;
}

}  // namespace nasion::stereo
