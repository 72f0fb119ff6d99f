// The targets the TMS target error is measured at (tracking/eval/TargetError.hpp): the 10-20
// positions C3, C4, F3, Fz, Cz of a head model and a cortical point 20 mm beneath C3, on the line
// from C3 towards the head's centre (the 10-20 centre between the preauricular points).
#pragma once

#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/eval/TargetError.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::enroll {

inline constexpr double kCorticalDepthMm = 20.0;

// Fails, naming the point, when the model lacks a 10-20 position or a fiducial.
core::Expected<std::vector<eval::Target>> tmsTargets(const phm::HeadModel& head);

}  // namespace nasion::enroll
