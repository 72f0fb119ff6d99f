#include "nasion/tracking/depth/PointToPlane.hpp"

#include <algorithm>

namespace nasion::depth {

PointToPlaneTerm::PointToPlaneTerm(const phm::HeadModel& phm, const View depthViews[2],
                                   const PointToPlaneConfig& config)
    : m_config(config), m_views{depthViews[0], depthViews[1]} {
  // The PHM's face, evenly subsampled to the configured maximum.
  std::size_t face = 0;
  for (std::uint8_t f : phm.faceMask) face += f;
  const std::size_t stride = std::max<std::size_t>(
      1, (face + config.maxPoints - 1) / std::max<std::size_t>(1, config.maxPoints));
  std::size_t k = 0;
  for (std::size_t i = 0; i < phm.vertices.size() && i < phm.faceMask.size(); ++i) {
    if (!phm.faceMask[i]) continue;
    if (k++ % stride != 0) continue;
    m_points.push_back(phm.vertices[i].cast<double>());
    m_normals.push_back(phm.normals[i].cast<double>());
  }
  for (int c = 0; c < 2; ++c) {
    const core::Intrinsics& K = m_views[c].K;
    m_rays[c].assign(static_cast<std::size_t>(K.width) * K.height, Eigen::Vector3f::Zero());
    for (int y = 0; y < K.height; ++y) {
      for (int x = 0; x < K.width; ++x) {
        core::Vec2 xy;
        if (core::unprojectNormalized(K, core::Vec2(x, y), xy))
          m_rays[c][static_cast<std::size_t>(y) * K.width + x] =
              Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), 1.0f);
      }
    }
  }
}

void PointToPlaneTerm::accumulate(const DepthImages& depth, const Se3& ref_T_head, double biasMm,
                                  double gateMm, core::NormalEquations& ne,
                                  PointToPlaneStats& stats) const noexcept {
  const double wd = 1.0 / (m_config.sigmaMm * m_config.sigmaMm);
  const core::Mat3 RT = ref_T_head.rotationMatrix();
  for (int c = 0; c < 2; ++c) {
    if (depth.image[c] == nullptr) continue;
    const View& v = m_views[c];
    const core::Mat3 Rd = v.cam_T_ref.rotationMatrix();
    const Vec3 td = v.cam_T_ref.translation();
    const int w = v.K.width, h = v.K.height;
    for (std::size_t j = 0; j < m_points.size(); ++j) {
      Correspondence k;
      k.point = ref_T_head * m_points[j];
      k.normal = RT * m_normals[j];
      const Vec3 qd = Rd * k.point + td;
      if ((Rd * k.normal).dot(qd) >= 0) continue;  // faces away from this camera
      core::Vec2 uv;
      if (!core::project(v.K, qd, uv)) continue;
      const int x = static_cast<int>(std::lround(uv.x())),
                y = static_cast<int>(std::lround(uv.y()));
      if (x < 0 || y < 0 || x >= w || y >= h) continue;
      const std::size_t px = static_cast<std::size_t>(y) * w + x;
      const std::uint16_t z = depth.image[c][px];
      const Eigen::Vector3f& ray = m_rays[c][px];
      if (ray.z() == 0) continue;
      ++stats.facing;
      if (z == 0) continue;
      ++stats.associated;
      const Vec3 sd = ray.cast<double>() * static_cast<double>(z);
      k.ray = Rd.transpose() * ray.cast<double>().normalized();
      k.measured = Rd.transpose() * (sd - td) - biasMm * k.ray;
      if ((k.point - k.measured).norm() > gateMm) continue;
      core::Vec7 J;
      const double e = pointToPlaneResidual(k, &J);
      const double hw = core::huberWeight(std::abs(e), m_config.huberMm);
      ne.H += (wd * hw) * J * J.transpose();
      ne.g += (wd * hw) * J * e;
      ne.chi2 += wd * hw * e * e;
      ++ne.residuals;
      stats.sumSquaresMm2 += e * e;
      ++stats.inliers;
    }
  }
}

}  // namespace nasion::depth
