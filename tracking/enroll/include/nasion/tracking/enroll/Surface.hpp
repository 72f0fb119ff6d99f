// A triangle mesh as a surface to measure on: ray casts (the 10-20 arcs) and closest points with
// the surface normal there (point-to-plane registration). Units and frame are the mesh's (mm).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::enroll {

using Triangle = std::array<std::uint32_t, 3>;

class Surface {
 public:
  // Copies the mesh and bins its triangles in a uniform grid of `cellMm` cells. Triangles with an
  // index out of range are left out.
  Surface(std::span<const Eigen::Vector3f> vertices, std::span<const Triangle> triangles,
          double cellMm = 8.0);

  // The nearest hit along origin + t dir, t > 0 (Moeller-Trumbore over every triangle); false on
  // no hit. dir need not be unit.
  bool raycast(const core::Vec3& origin, const core::Vec3& dir, core::Vec3& hit) const noexcept;

  // The closest surface point to p no further than maxDistanceMm (at most one grid cell beyond
  // cellMm is searched per cellMm of distance), with the unit normal of its triangle
  // (counter-clockwise seen from outside). False when nothing is that close.
  bool closest(const core::Vec3& p, double maxDistanceMm, core::Vec3& q,
               core::Vec3& normal) const noexcept;

  std::size_t triangleCount() const noexcept { return m_tris.size(); }

 private:
  std::vector<core::Vec3> m_v;
  std::vector<Triangle> m_tris;
  core::Vec3 m_origin = core::Vec3::Zero();
  double m_cell = 8.0;
  std::array<int, 3> m_dims{};
  std::vector<std::uint32_t> m_cellStart;  // CSR over cells: triangles binned by bounding box
  std::vector<std::uint32_t> m_cellTris;
};

}  // namespace nasion::enroll
