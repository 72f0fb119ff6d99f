// The random numbers of the sensor model: per-pixel streams (tracking/core/Random.hpp) and normal
// deviates drawn from them through a table.
#pragma once

#include <vector>

#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

// One stream per (seed, device, frame): a fast generator, identical on every machine.
using NoiseStream = core::XorShift64Star;

// N(0, 1) samples by the inverse CDF at 65536 equally likely quantiles (exact to the table's
// resolution, identical everywhere), indexed by a random 16-bit number.
const std::vector<float>& gaussianTable();

}  // namespace nasion::sim
