// The TMS target error of a pose sequence (tracking/eval/TargetError.hpp) for `nasion eval` and
// `nasion bench accuracy`: the model the poses were tracked with is registered to the true head
// by landmarks and then its face (tracking/enroll/HeadRegistration.hpp), and the targets are the
// true head's C3, C4, F3, Fz, Cz and the point 20 mm beneath C3.
#pragma once

#include <string>
#include <vector>

#include "nasion/tracking/enroll/HeadRegistration.hpp"
#include "nasion/tracking/eval/TargetError.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::cli {

struct TargetFigures {
  enroll::HeadRegistration registration;  // head_T_model (identity when no model was given)
  eval::TargetReport report;
};

// model == nullptr: the poses are of the true head frame itself (a method without a PHM).
core::Expected<TargetFigures> targetFigures(const phm::HeadModel* model,
                                            const phm::HeadModel& truthModel,
                                            const std::vector<eval::Sample>& est,
                                            const std::vector<eval::Sample>& truth);

// One line: "target error median X mm, p95 Y, max Z (N frames x 6 targets; ...)".
std::string targetLine(const TargetFigures& f);
// The JSON object {"median_mm":...,"p95_mm":...,"max_mm":...,"frames":...,"per_target":{...},
// "registration":{...}}.
std::string targetJson(const TargetFigures& f);

}  // namespace nasion::cli
