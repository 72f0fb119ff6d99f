// The named points of a synthetic subject on its own surface (S_head, mm): nasion (landmark 27),
// inion and the preauricular points by ray casts at the Frankfort-plane height, and the 10-20 EEG
// positions by the standard arc-length construction over the scalp (tracking/phm/README.md).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "nasion/sim/subject/Mesh.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::sim {

// earZ: the Frankfort-plane height (S_head z, mm), about 12 mm below the eyes.
core::Expected<std::vector<phm::NamedPoint>> placeNamedPoints(
    const std::vector<Eigen::Vector3f>& positions, const std::vector<Triangle>& triangles,
    const Eigen::Vector3d& nasion, double earZ);

}  // namespace nasion::sim
