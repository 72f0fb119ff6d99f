#include "nasion/tracking/depth/DepthAgreement.hpp"

#include <cmath>

namespace nasion::depth {

namespace {

// The reading at (x, y) of depth camera c as a point in S_ref (through ref_T_cam, that camera's
// pose), the bias removed along its ray.
bool readingAt(const PointToPlaneTerm& term, const DepthImages& depth, int c, const Se3& ref_T_cam,
               int x, int y, double biasMm, Vec3& out) noexcept {
  const View& v = term.view(c);
  if (x < 0 || y < 0 || x >= v.K.width || y >= v.K.height) return false;
  const std::size_t px = static_cast<std::size_t>(y) * v.K.width + x;
  const std::uint16_t z = depth.image[c][px];
  const Eigen::Vector3f& ray = term.rays(c)[px];
  if (z == 0 || ray.z() == 0) return false;
  const Vec3 r = ray.cast<double>();
  const Vec3 inCamera = r * static_cast<double>(z) - biasMm * r.normalized();
  out = ref_T_cam * inCamera;
  return true;
}

}  // namespace

DepthAgreementResult depthAgreement(const PointToPlaneTerm& term, const DepthImages& depth,
                                    const Se3& ref_T_head, double biasMm,
                                    const DepthAgreementConfig& config) noexcept {
  DepthAgreementResult r;
  if (depth.image[0] == nullptr || depth.image[1] == nullptr) return r;
  const View& sub = term.view(1);
  const View& master = term.view(0);
  const core::Mat3 RT = ref_T_head.rotationMatrix();
  const core::Mat3 Rs = sub.cam_T_ref.rotationMatrix();
  const Vec3 ts = sub.cam_T_ref.translation();
  const std::span<const Vec3> points = term.facePoints(), normals = term.faceNormals();
  const Se3 ref_T_cam[2] = {master.cam_T_ref.inverse(), sub.cam_T_ref.inverse()};
  const int span = config.normalSpanPx;
  core::NormalEquations ne;
  for (int it = 0; it < config.iterations; ++it) {
    const double gate = it < 2 ? config.gateMm : 0.5 * config.gateMm;
    ne.clear();
    double sum2 = 0;
    int used = 0;
    for (std::size_t j = 0; j < points.size(); ++j) {
      // The subordinate's reading where this face point projects (if it faces that camera).
      const Vec3 p = ref_T_head * points[j];
      const Vec3 qs = Rs * p + ts;
      if ((Rs * (RT * normals[j])).dot(qs) >= 0) continue;
      core::Vec2 uv;
      if (!core::project(sub.K, qs, uv)) continue;
      Vec3 s;
      if (!readingAt(term, depth, 1, ref_T_cam[1], static_cast<int>(std::lround(uv.x())),
                     static_cast<int>(std::lround(uv.y())), biasMm, s))
        continue;
      s = r.correction * s;
      // The master's surface there: its reading and the normal of its neighbours.
      const Vec3 qm = master.cam_T_ref * s;
      if (!core::project(master.K, qm, uv)) continue;
      const int x = static_cast<int>(std::lround(uv.x())),
                y = static_cast<int>(std::lround(uv.y()));
      Vec3 m, l, rr, u, d;
      if (!readingAt(term, depth, 0, ref_T_cam[0], x, y, biasMm, m) ||
          !readingAt(term, depth, 0, ref_T_cam[0], x - span, y, biasMm, l) ||
          !readingAt(term, depth, 0, ref_T_cam[0], x + span, y, biasMm, rr) ||
          !readingAt(term, depth, 0, ref_T_cam[0], x, y - span, biasMm, u) ||
          !readingAt(term, depth, 0, ref_T_cam[0], x, y + span, biasMm, d))
        continue;
      if ((rr - l).norm() > 2 * config.maxNormalStepMm ||
          (d - u).norm() > 2 * config.maxNormalStepMm)
        continue;
      Vec3 n = (rr - l).cross(d - u);
      if (n.norm() < 1e-9) continue;
      n.normalize();
      Correspondence k;
      k.point = s;
      k.normal = n;
      k.measured = m;
      k.ray = Vec3::Zero();
      core::Vec7 J;
      const double e = pointToPlaneResidual(k, &J);
      if (std::abs(e) > gate) continue;
      const double w = core::huberWeight(std::abs(e), config.huberMm);
      ne.H += w * J * J.transpose();
      ne.g += w * J * e;
      ne.chi2 += w * e * e;
      ++ne.residuals;
      sum2 += e * e;
      ++used;
    }
    r.points = used;
    r.rmsMm = used > 0 ? std::sqrt(sum2 / used) : -1;
    core::Vec7 step;
    if (!stepPose(ne, r.correction, step, r.status)) return r;
  }
  r.status = core::SolveStatus::Converged;
  return r;
}

}  // namespace nasion::depth
