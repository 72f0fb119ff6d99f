#include "nasion/tracking/stereo/Triangulation.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <utility>

#include "nasion/tracking/stereo/RigidAlignment.hpp"

namespace nasion::stereo {

bool triangulate(const View& a, const Vec2& uvA, const View& b, const Vec2& uvB, double sigmaPx,
                 Vec3& point, core::Mat3* cov) noexcept {
  Vec2 xa, xb;
  if (!core::unprojectNormalized(a.K, uvA, xa) || !core::unprojectNormalized(b.K, uvB, xb))
    return false;
  // DLT: x ~ P X with P = [R | t] (normalised coordinates), rows x P3 - P1, y P3 - P2.
  Eigen::Matrix4d A;
  const auto rows = [&](const View& v, const Vec2& x, int r) {
    const Eigen::Matrix<double, 3, 4> P = v.cam_T_ref.matrix().topRows<3>();
    A.row(r) = x.x() * P.row(2) - P.row(0);
    A.row(r + 1) = x.y() * P.row(2) - P.row(1);
  };
  rows(a, xa, 0);
  rows(b, xb, 2);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  point = h.head<3>() / h(3);
  // Refinement on the pixel reprojection error.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (int it = 0; it < 5; ++it) {
    H.setZero();
    Vec3 g = Vec3::Zero();
    for (const auto& [v, uv] :
         {std::pair<const View*, Vec2>{&a, uvA}, std::pair<const View*, Vec2>{&b, uvB}}) {
      const Vec3 pc = v->cam_T_ref * point;
      Vec2 proj;
      core::Mat23 J;
      if (!core::project(v->K, pc, proj, &J)) return false;
      const core::Mat23 Jp = J * v->cam_T_ref.rotationMatrix();
      const Vec2 r = proj - uv;
      H += Jp.transpose() * Jp;
      g += Jp.transpose() * r;
    }
    const Vec3 step = -H.ldlt().solve(g);
    point += step;
    if (step.norm() < 1e-6) break;
  }
  if ((a.cam_T_ref * point).z() <= 0 || (b.cam_T_ref * point).z() <= 0) return false;
  if (cov) *cov = H.inverse() * (sigmaPx * sigmaPx);
  return true;
}

double alignToLandmarkPairs(const View& a, std::span<const Vec2> uvA, const View& b,
                            std::span<const Vec2> uvB, std::span<const Vec3> model, double sigmaPx,
                            double cauchyMm, Se3& ref_T_head) noexcept {
  const std::size_t n = std::min({uvA.size(), uvB.size(), model.size()});
  if (n > kMaxLandmarkPairs) return -1;
  Vec3 points[kMaxLandmarkPairs], modelPoints[kMaxLandmarkPairs];
  double weights[kMaxLandmarkPairs];
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 X;
    core::Mat3 C;
    if (!triangulate(a, uvA[i], b, uvB[i], sigmaPx, X, &C)) continue;
    points[m] = X;
    modelPoints[m] = model[i];
    weights[m] = 1.0 / std::max(1e-6, C.trace() / 3.0);
    ++m;
  }
  return alignRigid({modelPoints, m}, {points, m}, {weights, m}, cauchyMm, ref_T_head);
}

}  // namespace nasion::stereo
