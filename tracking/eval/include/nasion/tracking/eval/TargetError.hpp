// The error that matters for TMS: per frame, the distance between where the box says a target of
// the brain is and where it is. A target is a point of the true head (S_head of the truth, mm);
// the box's pose is that of its own model's frame, so the model is first registered to the true
// head (head_T_model; tracking/enroll's registerModelToHead does it the way a navigator registers
// a model to the MRI scalp) and the box places the target at
//   est_ref_T_model(t) * head_T_model^-1 * target,
// against the truth's ref_T_head(t) * target.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::eval {

struct Target {
  std::string name;
  core::Vec3 pHeadMm = core::Vec3::Zero();  // in the true head's frame
};

struct Percentiles {
  std::size_t count = 0;
  double medianMm = 0, p95Mm = 0, maxMm = 0;
};

struct TargetReport {
  Percentiles all;                     // every (frame, target) pair
  std::vector<Percentiles> perTarget;  // in the order of the targets given
  std::vector<std::string> names;
  std::size_t frames = 0;         // valid estimate frames with a truth sample
  std::size_t framesOver5Mm = 0;  // valid frames where some target is off by more than 5 mm
};

// Valid estimate frames are matched to valid truth samples within toleranceUs (interpolated as
// compare() does); invalid frames are not counted (the failure rate counts them).
TargetReport targetError(const std::vector<Sample>& est, const std::vector<Sample>& truth,
                         const core::Se3& head_T_model, std::span<const Target> targets,
                         std::int64_t toleranceUs = 2000);

// Median, 95th percentile (nearest rank) and maximum of v.
Percentiles percentiles(std::vector<double> v);

}  // namespace nasion::eval
