// A software rasteriser for the synthetic Kinects: triangles in a camera frame (mm) projected
// through the full Azure Kinect lens model (core::project, Brown-Conrady with distortion), into a
// visibility buffer (G-buffer): per pixel the camera Z (mm), the triangle and its perspective-
// correct barycentric coordinates. Shading is a second pass over that buffer (Shade.hpp), so each
// visible pixel is shaded once and any pixel can be traced back to the surface point it shows
// (used to annotate the head scan and by the render-geometry tests).
//
// Vertices are projected exactly; inside a triangle the image position is interpolated linearly
// in distorted pixel space. On the head scan's triangles (a few pixels wide) the error of that
// against projecting every surface point is far below 0.01 px.
//
// Pixel (0, 0) is the centre of the top-left pixel (OpenCV, as core::project). A pixel is covered
// when its centre is inside the triangle or on its edge; the depth test keeps the nearest surface.
// No heap allocation after construction.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "nasion/tracking/core/CameraModel.hpp"

namespace nasion::sim {

using Triangle = std::array<std::uint32_t, 3>;

// Where a pixel's surface came from: mesh (0..kMaxMeshes-1) and triangle index.
inline constexpr int kMaxMeshes = 8;
inline constexpr std::int32_t kNoSurface = -1;
inline constexpr int kMeshShift = 28;
inline std::int32_t surfaceId(int mesh, std::uint32_t triangle) noexcept {
  return static_cast<std::int32_t>((static_cast<std::uint32_t>(mesh) << kMeshShift) | triangle);
}
inline int surfaceMesh(std::int32_t id) noexcept {
  return static_cast<int>(id >> kMeshShift);
}
inline std::uint32_t surfaceTriangle(std::int32_t id) noexcept {
  return static_cast<std::uint32_t>(id) & ((1u << kMeshShift) - 1u);
}

struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [x0, x1) x [y0, y1); empty when x1 <= x0
  bool empty() const noexcept { return x1 <= x0 || y1 <= y0; }
};

class Rasterizer {
 public:
  // maxVertices bounds the vertex count of one draw() call.
  Rasterizer(int width, int height, std::size_t maxVertices);

  int width() const noexcept { return m_width; }
  int height() const noexcept { return m_height; }

  // Resets the pixels drawn since the last clear (only those: the head covers a small part of a
  // 1080p frame).
  void clear() noexcept;
  // Draws triangles whose vertices are given in the camera frame (mm). Triangles with a vertex
  // behind the near plane or outside the lens model's metric radius are skipped.
  void draw(std::span<const Eigen::Vector3f> cameraPoints, std::span<const Triangle> triangles,
            int mesh, const core::Intrinsics& K) noexcept;

  // The G-buffer, row-major, width x height.
  const float* depthMm() const noexcept { return m_depth.data(); }  // +inf where no surface
  const std::int32_t* surface() const noexcept { return m_surface.data(); }
  // Perspective-correct barycentric weights of vertices 1 and 2 (vertex 0: 1 - b1 - b2).
  const float* bary1() const noexcept { return m_b1.data(); }
  const float* bary2() const noexcept { return m_b2.data(); }
  // Bounding box of every pixel written since clear().
  const PixelRect& dirty() const noexcept { return m_dirty; }
  // Projected pixel position of each vertex of the last draw() (NaN when it did not project).
  std::span<const Eigen::Vector2f> projected() const noexcept {
    return {m_screen.data(), m_lastCount};
  }

 private:
  int m_width, m_height;
  std::vector<float> m_depth;
  std::vector<std::int32_t> m_surface;
  std::vector<float> m_b1, m_b2;
  std::vector<Eigen::Vector2f> m_screen;
  std::vector<float> m_invZ;
  std::size_t m_lastCount = 0;
  PixelRect m_dirty;
};

}  // namespace nasion::sim
