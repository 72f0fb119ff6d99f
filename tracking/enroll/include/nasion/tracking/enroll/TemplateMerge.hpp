// The facial template: registered depth points of many frames merged into one surface with a
// per-point confidence (a surfel average, Keller et al. 2013 without the fusion of colour). Points
// fall into cells of `cellMm`; each cell keeps the confidence-weighted mean position and normal
// and the sum of the confidences. A point's confidence is the caller's (e.g. cos(incidence) over
// the depth variance at its range).
#pragma once

#include <cstdint>
#include <span>
#include <unordered_map>
#include <vector>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::enroll {

struct Surfel {
  core::Vec3 pMm = core::Vec3::Zero();
  core::Vec3 normal = core::Vec3::Zero();  // unit
  double confidence = 0;                   // sum of the merged points' confidences
  std::uint32_t count = 0;                 // points merged
};

class TemplateMerge {
 public:
  explicit TemplateMerge(double cellMm = 1.0) : m_cell(cellMm) {}

  // Adds one frame's points (already in the template frame) with their normals and confidences.
  // Points with a non-positive confidence or a zero normal are skipped.
  void add(std::span<const core::Vec3> pointsMm, std::span<const core::Vec3> normals,
           std::span<const double> confidence);

  // The surfels seen by at least minCount points with at least minConfidence in all.
  std::vector<Surfel> surfels(std::uint32_t minCount = 1, double minConfidence = 0) const;

  std::size_t cells() const noexcept { return m_cells.size(); }

 private:
  struct Acc {
    core::Vec3 p = core::Vec3::Zero(), n = core::Vec3::Zero();
    double w = 0;
    std::uint32_t count = 0;
  };
  double m_cell;
  std::unordered_map<std::uint64_t, Acc> m_cells;
};

}  // namespace nasion::enroll
