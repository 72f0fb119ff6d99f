#include "nasion/tracking/fusion/LandmarkTerm.hpp"

#include "nasion/tracking/stereo/Reprojection.hpp"

namespace nasion::fusion {

void LandmarkTerm::accumulate(std::span<const LandmarkObservation> observations,
                              const Se3& ref_T_head, core::NormalEquations& ne,
                              LandmarkStats& stats) const noexcept {
  const double wl = 1.0 / (m_sigmaPx * m_sigmaPx);
  for (const LandmarkObservation& o : observations) {
    Vec2 r;
    stereo::Mat26 Ji;
    if (!stereo::reprojectionResidual(m_color[o.camera], ref_T_head * m_model[o.index], o.uv, r,
                                      &Ji))
      continue;
    const double e = r.norm();
    const double hw = core::huberWeight(e, m_huberPx);
    ne.H.topLeftCorner<6, 6>() += (wl * hw) * Ji.transpose() * Ji;
    ne.g.head<6>() += (wl * hw) * Ji.transpose() * r;
    ne.chi2 += wl * hw * e * e;
    ne.residuals += 2;
    stats.sumSquaresPx2 += e * e;
    ++stats.used;
  }
}

}  // namespace nasion::fusion
