// What surrounds the subject: the wall behind it and the occluders that pass in front of the face
// (a hand sweeping across, an operator walking between the subject and the rig).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "nasion/sim/raster/Raster.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::sim {

struct Occlusion {
  double startS = 0, durationS = 0;
  enum class Kind : std::uint8_t { Hand, Operator } kind = Kind::Hand;
};

// An occluder: an ellipsoid (a UV sphere, in its own frame, mm) of one albedo (RGB, 0..255).
struct OccluderMesh {
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<Triangle> triangles;
  std::vector<Eigen::Vector3f> albedo;
};
OccluderMesh makeOccluder(Occlusion::Kind kind);

// Where oc's occluder is at session time tS (S_ref, mm; its axes are S_ref's): false when oc is not
// active then. The hand sweeps across 130 mm in front of the face (at distanceMm); the operator
// walks across 0.42 m from the rig, so both cameras lose the face, one after the other.
bool occluderPosition(const Occlusion& oc, double tS, double distanceMm,
                      core::Vec3& positionMm) noexcept;

// Albedo (RGB, 0..255) of the wall at a point of its plane (S_ref x, y in mm): painted plaster with
// a door frame, a poster and a skirting board, so the background has edges and texture like a
// clinic room.
Eigen::Vector3f wallAlbedo(double xMm, double yMm) noexcept;

}  // namespace nasion::sim
