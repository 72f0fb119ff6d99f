// Geometry on triangle meshes that the synthetic subjects are built with: points on triangles,
// ray casts, vertex normals, and the head scan's axes turned into S_head's.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "nasion/sim/raster/Raster.hpp"
#include "nasion/tracking/phm/Gltf.hpp"

namespace nasion::sim {

// A point on a triangle: p = (1 - b1 - b2) v0 + b1 v1 + b2 v2.
struct SurfacePoint {
  std::uint32_t triangle = 0;
  float b1 = 0, b2 = 0;
};
Eigen::Vector3f pointOn(const std::vector<Eigen::Vector3f>& positions,
                        const std::vector<Triangle>& triangles, const SurfacePoint& s) noexcept;

// The scan converted to S_head axes: glTF head scans have +y up and +z out of the face, so
// RAS = (-x, +z, +y). Units unchanged; normals and triangles carried over.
phm::TriangleMesh scanToRas(const phm::TriangleMesh& scan);

// Ray cast against a mesh: the nearest hit along origin + t dir with t > 0 (Moeller-Trumbore).
// Returns false on no hit.
bool raycast(const std::vector<Eigen::Vector3f>& positions, const std::vector<Triangle>& triangles,
             const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double& tHit,
             SurfacePoint* where = nullptr) noexcept;

// Per-vertex unit normals: area-weighted average of the adjacent faces' normals (faces counter-
// clockwise seen from outside).
std::vector<Eigen::Vector3f> vertexNormals(const std::vector<Eigen::Vector3f>& positions,
                                           const std::vector<Triangle>& triangles);

}  // namespace nasion::sim
