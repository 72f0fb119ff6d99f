#include "nasion/sim/subject/Mesh.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <limits>

namespace nasion::sim {

namespace {
using V3d = Eigen::Vector3d;
}  // namespace

Eigen::Vector3f pointOn(const std::vector<Eigen::Vector3f>& positions,
                        const std::vector<Triangle>& triangles, const SurfacePoint& s) noexcept {
  const Triangle& t = triangles[s.triangle];
  return positions[t[0]] * (1.0f - s.b1 - s.b2) + positions[t[1]] * s.b1 + positions[t[2]] * s.b2;
}

phm::TriangleMesh scanToRas(const phm::TriangleMesh& scan) {
  phm::TriangleMesh out = scan;
  const auto ras = [](const Eigen::Vector3f& v) { return Eigen::Vector3f(-v.x(), v.z(), v.y()); };
  for (auto& p : out.positions) p = ras(p);
  for (auto& n : out.normals) n = ras(n);
  // (x, y, z) -> (-x, z, y) has determinant +1 (a rotation): the winding is unchanged.
  return out;
}

bool raycast(const std::vector<Eigen::Vector3f>& positions, const std::vector<Triangle>& triangles,
             const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double& tHit,
             SurfacePoint* where) noexcept {
  double best = std::numeric_limits<double>::infinity();
  for (std::uint32_t k = 0; k < triangles.size(); ++k) {
    const Triangle& t = triangles[k];
    const V3d a = positions[t[0]].cast<double>(), b = positions[t[1]].cast<double>(),
              c = positions[t[2]].cast<double>();
    const V3d e1 = b - a, e2 = c - a;
    const V3d pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-14) continue;
    const double inv = 1.0 / det;
    const V3d tv = origin - a;
    const double u = tv.dot(pv) * inv;
    if (u < 0 || u > 1) continue;
    const V3d qv = tv.cross(e1);
    const double v = dir.dot(qv) * inv;
    if (v < 0 || u + v > 1) continue;
    const double tt = e2.dot(qv) * inv;
    if (tt > 1e-9 && tt < best) {
      best = tt;
      if (where) *where = {k, static_cast<float>(u), static_cast<float>(v)};
    }
  }
  if (!std::isfinite(best)) return false;
  tHit = best;
  return true;
}

std::vector<Eigen::Vector3f> vertexNormals(const std::vector<Eigen::Vector3f>& positions,
                                           const std::vector<Triangle>& triangles) {
  std::vector<Eigen::Vector3f> n(positions.size(), Eigen::Vector3f::Zero());
  for (const Triangle& t : triangles) {
    const Eigen::Vector3f f =
        (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]]);
    for (std::uint32_t v : t) n[v] += f;  // |f| = 2 x area: area weighting
  }
  for (auto& v : n) {
    const float l = v.norm();
    v = l > 0 ? Eigen::Vector3f(v / l) : Eigen::Vector3f(0, 1, 0);
  }
  return n;
}

}  // namespace nasion::sim
