// Reads the first triangle mesh of a binary glTF 2.0 file (.glb): positions, normals, texture
// coordinates and indices, as stored (no transform applied). Used to build head models from scans
// (assets/head-scan/LeePerrySmith.glb). Every offset, count and index is checked; errors
// name the file and the glTF field.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::phm {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;  // empty if the file has none
  std::vector<Eigen::Vector2f> uvs;      // TEXCOORD_0; empty if none
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

core::Expected<TriangleMesh> parseGlb(std::span<const std::uint8_t> bytes, std::string_view source);
core::Expected<TriangleMesh> loadGlb(const std::string& path);

}  // namespace nasion::phm
