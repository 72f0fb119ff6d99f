// The personalized head model (PHM) file: one versioned, checksummed binary file holding a
// subject's dense head surface in S_head (mm, RAS, origin at the nasion), its face-region mask,
// the 68 Multi-PIE landmarks, named points (nasion, inion, preauricular points, 10-20 EEG
// positions) and provenance. Format: tracking/phm/README.md.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::phm {

inline constexpr std::uint32_t kFormatVersion = 1;
inline constexpr std::size_t kLandmarkCount = 68;
inline constexpr std::size_t kMaxNameLength = 15;  // stored in 16 bytes, NUL-terminated

struct NamedPoint {
  std::string name;  // "nasion", "inion", "lpa", "rpa", "Fp1", "Cz", ...
  core::Vec3 pMm = core::Vec3::Zero();
};

struct HeadModel {
  std::string subjectId;
  std::vector<Eigen::Vector3f> vertices;  // S_head, mm
  std::vector<Eigen::Vector3f> normals;   // unit, one per vertex
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::uint8_t> faceMask;                  // per vertex: 1 inside the face region
  std::array<core::Vec3, kLandmarkCount> landmarks{};  // Multi-PIE 68, 0-based as dlib
  std::vector<NamedPoint> points;
  std::string
      provenance;  // JSON: source (face scan, 3DMM fit, MRI, synthetic), model, coefficients

  const NamedPoint* find(std::string_view name) const noexcept;
};

// Errors name the source, the byte offset and the section or field.
core::Expected<HeadModel> parsePhm(std::span<const std::uint8_t> bytes, std::string_view source);
// Fails only on values the format cannot hold (names too long, sizes over 4 G).
core::Expected<std::vector<std::uint8_t>> serializePhm(const HeadModel& model);

// Whether a model (well formed, as parsePhm returns it) has a surface a tracker can use: at least
// kMinVertices vertices and kMinTriangles triangles, finite coordinates within kMaxExtentMm of
// the origin, unit normals, triangles of three distinct vertices with at most
// kMaxDegenerateFraction of zero area, a non-empty face mask whose triangles cover at least
// kMinFaceAreaMm2, and landmarks that are spread like a face's. The error names `source` and the
// first reason (with the entry's index), e.g. "s.phm: unusable head model: normal 12 has length
// 0 (expected 1)".
core::Status validatePhm(const HeadModel& model, std::string_view source);
inline constexpr std::size_t kMinVertices = 100;
inline constexpr std::size_t kMinTriangles = 100;
inline constexpr double kMaxExtentMm = 1000;           // a head in mm about its nasion
inline constexpr double kMaxNormalLengthError = 1e-3;  // float32 normals, normalised
inline constexpr double kDegenerateAreaMm2 = 1e-6;
inline constexpr double kMaxDegenerateFraction = 0.01;  // slivers of a scanned mesh
inline constexpr double kMinFaceAreaMm2 = 2000;         // about 45 x 45 mm; a face is ~ 150 x 200
inline constexpr double kMinLandmarkSpreadMm = 15;      // RMS distance from their centroid

// Reads, parses and validates (validatePhm): the one way a tracker's model is loaded.
core::Expected<HeadModel> loadPhm(const std::string& path);
core::Status savePhm(const HeadModel& model, const std::string& path);

// CRC-32 (IEEE 802.3, as zlib), used for the file checksum.
std::uint32_t crc32(std::span<const std::uint8_t> bytes) noexcept;

}  // namespace nasion::phm
