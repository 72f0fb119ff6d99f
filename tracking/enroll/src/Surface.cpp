#include "nasion/tracking/enroll/Surface.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nasion::enroll {

namespace {

// The closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
core::Vec3 closestOnTriangle(const core::Vec3& p, const core::Vec3& a, const core::Vec3& b,
                             const core::Vec3& c) noexcept {
  const core::Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const core::Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const core::Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

std::size_t cellIndex(const std::array<int, 3>& dims, int x, int y, int z) noexcept {
  return (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims[1]) +
          static_cast<std::size_t>(y)) *
             static_cast<std::size_t>(dims[0]) +
         static_cast<std::size_t>(x);
}

}  // namespace

Surface::Surface(std::span<const Eigen::Vector3f> vertices, std::span<const Triangle> triangles,
                 double cellMm)
    : m_cell(cellMm) {
  m_v.reserve(vertices.size());
  for (const Eigen::Vector3f& v : vertices) m_v.push_back(v.cast<double>());
  m_tris.reserve(triangles.size());
  for (const Triangle& t : triangles) {
    if (t[0] < m_v.size() && t[1] < m_v.size() && t[2] < m_v.size()) m_tris.push_back(t);
  }
  if (m_v.empty()) return;
  core::Vec3 lo = m_v[0], hi = m_v[0];
  for (const core::Vec3& v : m_v) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  m_origin = lo;
  for (int k = 0; k < 3; ++k)
    m_dims[static_cast<std::size_t>(k)] = 1 + static_cast<int>((hi[k] - lo[k]) / m_cell);
  const std::size_t cells = static_cast<std::size_t>(m_dims[0]) *
                            static_cast<std::size_t>(m_dims[1]) *
                            static_cast<std::size_t>(m_dims[2]);
  // Two passes (count, fill) over the cells each triangle's bounding box covers.
  std::vector<std::uint32_t> count(cells + 1, 0);
  const auto forCells = [&](const Triangle& t, auto&& fn) {
    core::Vec3 a = m_v[t[0]].cwiseMin(m_v[t[1]]).cwiseMin(m_v[t[2]]);
    core::Vec3 b = m_v[t[0]].cwiseMax(m_v[t[1]]).cwiseMax(m_v[t[2]]);
    std::array<int, 3> i0{}, i1{};
    for (std::size_t k = 0; k < 3; ++k) {
      const auto kk = static_cast<Eigen::Index>(k);
      i0[k] = std::clamp(static_cast<int>((a[kk] - m_origin[kk]) / m_cell), 0, m_dims[k] - 1);
      i1[k] = std::clamp(static_cast<int>((b[kk] - m_origin[kk]) / m_cell), 0, m_dims[k] - 1);
    }
    for (int z = i0[2]; z <= i1[2]; ++z)
      for (int y = i0[1]; y <= i1[1]; ++y)
        for (int x = i0[0]; x <= i1[0]; ++x) fn(cellIndex(m_dims, x, y, z));
  };
  for (const Triangle& t : m_tris) forCells(t, [&](std::size_t c) { ++count[c + 1]; });
  for (std::size_t c = 0; c < cells; ++c) count[c + 1] += count[c];
  m_cellStart = count;
  m_cellTris.resize(count[cells]);
  for (std::uint32_t i = 0; i < m_tris.size(); ++i)
    forCells(m_tris[i], [&](std::size_t c) { m_cellTris[count[c]++] = i; });
}

bool Surface::raycast(const core::Vec3& origin, const core::Vec3& dirIn,
                      core::Vec3& hit) const noexcept {
  const core::Vec3 dir = dirIn.normalized();
  double best = std::numeric_limits<double>::infinity();
  for (const Triangle& t : m_tris) {
    const core::Vec3 &a = m_v[t[0]], &b = m_v[t[1]], &c = m_v[t[2]];
    const core::Vec3 e1 = b - a, e2 = c - a, pv = dir.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-12) continue;
    const double inv = 1.0 / det;
    const core::Vec3 tv = origin - a;
    const double u = tv.dot(pv) * inv;
    if (u < 0 || u > 1) continue;
    const core::Vec3 qv = tv.cross(e1);
    const double v = dir.dot(qv) * inv;
    if (v < 0 || u + v > 1) continue;
    const double th = e2.dot(qv) * inv;
    if (th > 1e-9 && th < best) best = th;
  }
  if (!std::isfinite(best)) return false;
  hit = origin + dir * best;
  return true;
}

bool Surface::closest(const core::Vec3& p, double maxDistanceMm, core::Vec3& q,
                      core::Vec3& normal) const noexcept {
  if (m_cellStart.empty()) return false;
  std::array<int, 3> i0{}, i1{};
  for (std::size_t k = 0; k < 3; ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    const double lo = (p[kk] - maxDistanceMm - m_origin[kk]) / m_cell,
                 hi = (p[kk] + maxDistanceMm - m_origin[kk]) / m_cell;
    if (hi < 0 || lo >= m_dims[k]) return false;
    i0[k] = std::max(0, static_cast<int>(std::floor(lo)));
    i1[k] = std::min(m_dims[k] - 1, static_cast<int>(std::floor(hi)));
  }
  double best = maxDistanceMm * maxDistanceMm;
  std::uint32_t bestTri = std::numeric_limits<std::uint32_t>::max();
  for (int z = i0[2]; z <= i1[2]; ++z)
    for (int y = i0[1]; y <= i1[1]; ++y)
      for (int x = i0[0]; x <= i1[0]; ++x) {
        const std::size_t c = cellIndex(m_dims, x, y, z);
        for (std::uint32_t k = m_cellStart[c]; k < m_cellStart[c + 1]; ++k) {
          const Triangle& t = m_tris[m_cellTris[k]];
          const core::Vec3 cq = closestOnTriangle(p, m_v[t[0]], m_v[t[1]], m_v[t[2]]);
          const double d2 = (cq - p).squaredNorm();
          if (d2 < best) {
            best = d2;
            q = cq;
            bestTri = m_cellTris[k];
          }
        }
      }
  if (bestTri == std::numeric_limits<std::uint32_t>::max()) return false;
  const Triangle& t = m_tris[bestTri];
  normal = (m_v[t[1]] - m_v[t[0]]).cross(m_v[t[2]] - m_v[t[0]]).normalized();
  return true;
}

}  // namespace nasion::enroll
