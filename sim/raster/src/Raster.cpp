#include "nasion/sim/raster/Raster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nasion::sim {

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNearMm = 50.0f;
}  // namespace

Rasterizer::Rasterizer(int width, int height, std::size_t maxVertices)
    : m_width(width),
      m_height(height),
      m_depth(static_cast<std::size_t>(width) * height, kInf),
      m_surface(m_depth.size(), kNoSurface),
      m_b1(m_depth.size(), 0.0f),
      m_b2(m_depth.size(), 0.0f),
      m_screen(maxVertices),
      m_invZ(maxVertices) {
  m_dirty = {0, 0, width, height};
  clear();
}

void Rasterizer::clear() noexcept {
  if (!m_dirty.empty()) {
    for (int y = m_dirty.y0; y < m_dirty.y1; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * m_width;
      std::fill(m_depth.begin() + static_cast<std::ptrdiff_t>(row + m_dirty.x0),
                m_depth.begin() + static_cast<std::ptrdiff_t>(row + m_dirty.x1), kInf);
      std::fill(m_surface.begin() + static_cast<std::ptrdiff_t>(row + m_dirty.x0),
                m_surface.begin() + static_cast<std::ptrdiff_t>(row + m_dirty.x1), kNoSurface);
    }
  }
  m_dirty = {m_width, m_height, 0, 0};
}

void Rasterizer::draw(std::span<const Eigen::Vector3f> cameraPoints,
                      std::span<const Triangle> triangles, int mesh,
                      const core::Intrinsics& K) noexcept {
  const std::size_t n = std::min(cameraPoints.size(), m_screen.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cameraPoints[i];
    core::Vec2 uv;
    if (p.z() > kNearMm && core::project(K, p.cast<double>(), uv)) {
      m_screen[i] = uv.cast<float>();
      m_invZ[i] = 1.0f / p.z();
    } else {
      m_screen[i] = {nan, nan};
      m_invZ[i] = 0.0f;
    }
  }
  m_lastCount = n;

  for (std::uint32_t t = 0; t < triangles.size(); ++t) {
    const Triangle& tri = triangles[t];
    if (tri[0] >= n || tri[1] >= n || tri[2] >= n) continue;
    const Eigen::Vector2f a = m_screen[tri[0]], b = m_screen[tri[1]], c = m_screen[tri[2]];
    if (m_invZ[tri[0]] == 0.0f || m_invZ[tri[1]] == 0.0f || m_invZ[tri[2]] == 0.0f) continue;
    // Signed doubled area; both windings are drawn (the depth test resolves visibility).
    const float area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-12f) continue;
    const float invArea = 1.0f / area;
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
    const int x1 =
        std::min(m_width - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
    const int y1 =
        std::min(m_height - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    if (x0 > x1 || y0 > y1) continue;
    const float iz0 = m_invZ[tri[0]], iz1 = m_invZ[tri[1]], iz2 = m_invZ[tri[2]];
    const std::int32_t id = surfaceId(mesh, t);
    bool wrote = false;
    for (int y = y0; y <= y1; ++y) {
      const float py = static_cast<float>(y);
      const std::size_t row = static_cast<std::size_t>(y) * m_width;
      for (int x = x0; x <= x1; ++x) {
        const float px = static_cast<float>(x);
        // Screen-space barycentrics (edge functions normalised by the area).
        const float w1 =
            ((px - a.x()) * (c.y() - a.y()) - (py - a.y()) * (c.x() - a.x())) * invArea;
        const float w2 =
            ((b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x())) * invArea;
        const float w0 = 1.0f - w1 - w2;
        if (w0 < 0.0f || w1 < 0.0f || w2 < 0.0f) continue;
        const float invZ = w0 * iz0 + w1 * iz1 + w2 * iz2;
        const float z = 1.0f / invZ;
        const std::size_t i = row + static_cast<std::size_t>(x);
        if (z >= m_depth[i]) continue;
        m_depth[i] = z;
        m_surface[i] = id;
        // Perspective-correct weights: (w_k / z_k) / sum(w_j / z_j).
        m_b1[i] = w1 * iz1 * z;
        m_b2[i] = w2 * iz2 * z;
        wrote = true;
      }
    }
    if (wrote) {
      m_dirty.x0 = std::min(m_dirty.x0, x0);
      m_dirty.y0 = std::min(m_dirty.y0, y0);
      m_dirty.x1 = std::max(m_dirty.x1, x1 + 1);
      m_dirty.y1 = std::max(m_dirty.y1, y1 + 1);
    }
  }
}

}  // namespace nasion::sim
