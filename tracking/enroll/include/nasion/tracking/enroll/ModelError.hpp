// An enrolled model judged against the true head: registered as a navigator registers a model to
// the MRI scalp (registerModelToHead: landmarks, then the face), then the true face's vertices to
// the model's surface, the 68 landmarks and the 10-20 positions compared.
#pragma once

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/HeadRegistration.hpp"
#include "nasion/tracking/eval/TargetError.hpp"

namespace nasion::enroll {

struct ModelError {
  HeadRegistration registration;
  double faceRmsMm = 0;         // true face vertices (faceMask) to the model's surface
  eval::Percentiles landmarks;  // the 68, registered
  eval::Percentiles tenTwenty;  // the 10-20 positions (not the fiducials), registered
  double f3Mm = -1, f4Mm = -1;  // -1: missing from a model
};

core::Expected<ModelError> modelError(const phm::HeadModel& model, const phm::HeadModel& truth);

}  // namespace nasion::enroll
