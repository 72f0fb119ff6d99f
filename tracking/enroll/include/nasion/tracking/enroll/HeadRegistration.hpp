// Registration of a head model to a head surface the way a navigator registers a model to the
// patient's MRI scalp: a least-squares rigid fit of corresponding points (nasion, lpa, rpa and the
// 68 landmarks), then point-to-plane ICP of the model's face onto the surface. The landmark fit
// alone inherits the landmarks' placement error (several mm); the surface fit aligns the model as
// the tracker aligns it to the cameras, by its face.
#pragma once

#include <span>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/Surface.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::enroll {

struct IcpCriteria {
  int maxIterations = 40;
  double relativeChange = 1e-7;  // stop when the step is below this (rad, and mm / 100 mm)
  double maxDistanceMm = 8.0;    // correspondences further than this are outliers at start
  double finalDistanceMm = 3.0;  // ... shrinking to this over the iterations (trimmed ICP)
};

enum class IcpStatus { Converged, MaxIterations, TooFewPoints };

struct IcpResult {
  core::Se3 target_T_source;
  double rmsMm = 0;           // point-to-plane RMS of the inliers at the end
  double inlierFraction = 0;  // of the source points
  int iterations = 0;
  IcpStatus status = IcpStatus::TooFewPoints;
};

// Point-to-plane ICP of `source` points (their frame) onto `target`, from `start`
// (target_T_source). Correspondences: the closest surface point within the current distance.
IcpResult icpPointToPlane(std::span<const core::Vec3> source, const Surface& target,
                          const core::Se3& start, const IcpCriteria& criteria = {});

// Least-squares rigid fit dst ~ T src of corresponding points (Kabsch); needs 3 or more points.
core::Expected<core::Se3> fitRigid(std::span<const core::Vec3> src,
                                   std::span<const core::Vec3> dst);

struct HeadRegistration {
  core::Se3 head_T_model;            // maps the model's points into the head's frame
  double landmarkRmsMm = 0;          // the point fit's RMS (nasion, lpa, rpa, 68 landmarks)
  core::Se3 head_T_model_landmarks;  // the point fit alone
  IcpResult icp;                     // the surface refinement
};

// `model` registered to `head` (whose surface is `headSurface`). Fails when a model lacks nasion,
// lpa or rpa, or the ICP finds too few correspondences.
core::Expected<HeadRegistration> registerModelToHead(const phm::HeadModel& model,
                                                     const phm::HeadModel& head,
                                                     const Surface& headSurface,
                                                     const IcpCriteria& criteria = {});

// A model's surface as a Surface.
Surface surfaceOf(const phm::HeadModel& model);

}  // namespace nasion::enroll
