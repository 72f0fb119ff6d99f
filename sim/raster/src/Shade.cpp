#include "nasion/sim/raster/Shade.hpp"

#include <algorithm>
#include <cmath>

namespace nasion::sim {

Eigen::Vector3f sampleBilinear(const RgbImage& img, float x, float y) noexcept {
  x = std::clamp(x, 0.0f, static_cast<float>(img.width - 1));
  y = std::clamp(y, 0.0f, static_cast<float>(img.height - 1));
  const int x0 = std::min(static_cast<int>(x), img.width - 2 < 0 ? 0 : img.width - 2);
  const int y0 = std::min(static_cast<int>(y), img.height - 2 < 0 ? 0 : img.height - 2);
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const auto px = [&](int xx, int yy) {
    const std::uint8_t* p = img.rgb.data() + (static_cast<std::size_t>(yy) * img.width + xx) * 3;
    return Eigen::Vector3f(p[0], p[1], p[2]);
  };
  return (px(x0, y0) * (1 - fx) + px(x1, y0) * fx) * (1 - fy) +
         (px(x0, y1) * (1 - fx) + px(x1, y1) * fx) * fy;
}

void shade(const Rasterizer& r, std::span<const MeshLook> meshes, const Lighting& light,
           std::uint8_t* rgb) noexcept {
  const PixelRect& d = r.dirty();
  const Eigen::Vector3f L = light.towardLight.normalized();
  // Shading of a surface facing the camera squarely: the photograph's own lighting level.
  const float frontal = light.ambient + light.diffuse * std::max(0.0f, -L.z());
  for (int y = d.y0; y < d.y1; ++y) {
    for (int x = d.x0; x < d.x1; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * r.width() + x;
      const std::int32_t id = r.surface()[i];
      if (id == kNoSurface) continue;
      const int m = surfaceMesh(id);
      if (m >= static_cast<int>(meshes.size())) continue;
      const MeshLook& look = meshes[static_cast<std::size_t>(m)];
      Eigen::Vector3f n = interpolateAt(r, look.triangles, look.normalsCamera, i);
      const float len = n.norm();
      if (len > 0) n /= len;
      const float s = light.ambient + light.diffuse * std::max(0.0f, n.dot(L));
      Eigen::Vector3f c = interpolateAt(r, look.triangles, look.albedo, i) * s;
      if (look.texture != nullptr && !look.texUv.empty()) {
        const float w = interpolateAt(r, look.triangles, look.texWeight, i);
        if (w > 0.0f) {
          const Eigen::Vector2f uv = interpolateAt(r, look.triangles, look.texUv, i);
          const Eigen::Vector3f t = sampleBilinear(*look.texture, uv.x(), uv.y()) * (s / frontal);
          c = c * (1.0f - w) + t * w;
        }
      }
      c *= light.exposure;
      std::uint8_t* o = rgb + i * 3;
      for (int k = 0; k < 3; ++k)
        o[k] = static_cast<std::uint8_t>(std::clamp(c[k] + 0.5f, 0.0f, 255.0f));
    }
  }
}

}  // namespace nasion::sim
