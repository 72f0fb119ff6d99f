#include "nasion/tracking/enroll/TemplateMerge.hpp"

#include <algorithm>
#include <cmath>

namespace nasion::enroll {

namespace {

// 21 bits per axis, offset so that +-1 km of cells of a millimetre fit.
std::uint64_t cellKey(std::int64_t x, std::int64_t y, std::int64_t z) noexcept {
  const auto q = [](std::int64_t v) {
    return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1FFFFFu;
  };
  return q(x) | (q(y) << 21) | (q(z) << 42);
}

}  // namespace

void TemplateMerge::add(std::span<const core::Vec3> pointsMm, std::span<const core::Vec3> normals,
                        std::span<const double> confidence) {
  const std::size_t n = std::min({pointsMm.size(), normals.size(), confidence.size()});
  for (std::size_t i = 0; i < n; ++i) {
    const double w = confidence[i];
    if (!(w > 0) || normals[i].squaredNorm() == 0) continue;
    // Into the nearest surfel within a cell's size (its mean, in this or a neighbouring cell), so
    // that noise along the normal does not split a surfel at a cell boundary; else a new one.
    const core::Vec3& x = pointsMm[i];
    const auto cx = static_cast<std::int64_t>(std::floor(x.x() / m_cell)),
               cy = static_cast<std::int64_t>(std::floor(x.y() / m_cell)),
               cz = static_cast<std::int64_t>(std::floor(x.z() / m_cell));
    Acc* best = nullptr;
    double bestD = m_cell * m_cell;
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const auto it = m_cells.find(cellKey(cx + dx, cy + dy, cz + dz));
          if (it == m_cells.end()) continue;
          const double d = (it->second.p / it->second.w - x).squaredNorm();
          if (d < bestD) {
            bestD = d;
            best = &it->second;
          }
        }
    Acc& a = best ? *best : m_cells[cellKey(cx, cy, cz)];
    a.p += w * pointsMm[i];
    a.n += w * normals[i].normalized();
    a.w += w;
    ++a.count;
  }
}

std::vector<Surfel> TemplateMerge::surfels(std::uint32_t minCount, double minConfidence) const {
  std::vector<Surfel> out;
  out.reserve(m_cells.size());
  for (const auto& [key, a] : m_cells) {
    if (a.count < minCount || a.w < minConfidence || a.n.squaredNorm() == 0) continue;
    out.push_back({a.p / a.w, a.n.normalized(), a.w, a.count});
  }
  return out;
}

}  // namespace nasion::enroll
