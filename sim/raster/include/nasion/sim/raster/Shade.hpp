// Shading of the rasteriser's visibility buffer into a color image, and the per-pixel surface
// quantities the depth sensor model needs. A mesh's look is per vertex: an albedo (RGB) blended
// with a texture sample (a face photograph) by a per-vertex weight, lit by one directional light
// plus ambient (Lambert). The photograph already carries its own lighting, so it is modulated
// only by the shading relative to a frontal surface.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "nasion/sim/raster/Raster.hpp"

namespace nasion::sim {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // stride = 3 * width
};

// What shading needs of one drawn mesh, indexed like its vertices.
struct MeshLook {
  std::span<const Triangle> triangles;
  std::span<const Eigen::Vector3f> normalsCamera;  // unit, in the camera frame of this render
  std::span<const Eigen::Vector3f> albedo;         // RGB, 0..255
  std::span<const Eigen::Vector2f> texUv;          // texture pixels; empty: no texture
  std::span<const float> texWeight;                // 0..1
  const RgbImage* texture = nullptr;
};

struct Lighting {
  Eigen::Vector3f towardLight{-0.35f, -0.55f, -0.76f};  // camera frame, unit: towards the light
  float ambient = 0.45f;
  float diffuse = 0.65f;
  float exposure = 1.0f;  // multiplies the result (camera exposure / gain)
};

// Writes the shaded pixels of every covered pixel into `rgb` (3 bytes per pixel, stride 3 * width)
// and leaves the others untouched. `meshes` is indexed by the mesh id used in draw().
void shade(const Rasterizer& r, std::span<const MeshLook> meshes, const Lighting& light,
           std::uint8_t* rgb) noexcept;

// Interpolates a per-vertex attribute at a covered pixel.
template <class V>
V interpolateAt(const Rasterizer& r, std::span<const Triangle> triangles, std::span<const V> attr,
                std::size_t pixel) noexcept {
  const Triangle& t = triangles[surfaceTriangle(r.surface()[pixel])];
  const float b1 = r.bary1()[pixel], b2 = r.bary2()[pixel];
  return attr[t[0]] * (1.0f - b1 - b2) + attr[t[1]] * b1 + attr[t[2]] * b2;
}

// Bilinear sample of an RGB image at pixel coordinates (0, 0 = centre of the top-left pixel),
// clamped at the border.
Eigen::Vector3f sampleBilinear(const RgbImage& img, float x, float y) noexcept;

}  // namespace nasion::sim
