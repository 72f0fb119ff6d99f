// A PHM with a smooth shape error, the stand-in (until enrollment exists) for a PHM built from a
// face scan: `nasion bench accuracy` tracks with it to measure what a model's shape error costs.
#pragma once

#include <cstdint>

#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::phm {

// What was removed from the raw bump field: its rigid part over the face.
struct RigidPart {
  double translationMm = 0;
  double rotationDeg = 0;
};

// 16 Gaussian bumps (sigma 25 mm, amplitudes uniform in [-1, 1], centred on vertices drawn by
// `seed`) along the normals, less their rigid part over the face region (linearised least
// squares), scaled so that the displacement's RMS over the face is rmsMm. Landmarks and named
// points move with the surface under them; normals and triangles are kept.
//
// The rigid part is removed because it is not a shape error: bumps 25 mm wide on a face 150 mm
// wide also tilt and shift it as a whole, which no tracker can tell from another choice of head
// frame and which registration to the MRI absorbs in use. `removed`, if given, receives its size at
// the final scale.
HeadModel perturbShape(const HeadModel& m, double rmsMm, std::uint64_t seed,
                       RigidPart* removed = nullptr);

}  // namespace nasion::phm
