// Enrollment from a face scan: the measurements of many frames (triangulated landmarks and the
// depth points around the face, S_ref) in, a complete PHM out. The steps
// (tracking/enroll/README.md):
//   1. the time-of-flight skin bias: the depth at the nose landmarks against their triangulated
//      depth (median over frames), removed from every depth point along its ray;
//   2. frame registration into one head frame: each frame seeded by a rigid fit of its landmarks
//      to the first frame's (or by the previous frame's pose), then refined by point-to-plane ICP
//      of its face points against the template made of all frames; the template is rebuilt and
//      every frame registered again, `rounds` times (a joint refinement: every frame is
//      registered to the mean of all, so drift does not accumulate); frames with too few
//      points or a bad ICP residual are rejected and counted;
//   3. the facial template: the registered points merged in a cylindrical grid (about the head's
//      vertical axis) by their mean per cell, and meshed;
//   4. the MakeHuman fit (fitHeadToFace), then a stiffness-regularised displacement of every
//      vertex along its normal (the mesh subdivided once) onto the template: data terms where the
//      template is, a membrane (graph Laplacian) term everywhere, so that the unseen scalp follows
//      smoothly; then the annotation again (landmarks, fiducials, face mask, 10-20).
// Pure: no I/O. The caller (firmware/session Enroll.hpp) reads the recordings.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/FaceFit.hpp"
#include "nasion/tracking/enroll/MakeHuman.hpp"

namespace nasion::enroll {

// The depth cameras in S_ref: a point p of camera c at depth z (mm along `axis`) is
// centre + z * ray; a bias b on z moves it by -b (p - centre) / z.
struct DepthCameras {
  core::Vec3 centre[2] = {core::Vec3::Zero(), core::Vec3::Zero()};
  core::Vec3 axis[2] = {core::Vec3::UnitZ(), core::Vec3::UnitZ()};
};

// One synchronous pair's measurements, S_ref, mm.
struct EnrollFrame {
  std::int64_t tUs = 0;
  bool haveLandmarks = false;  // fitted in both colour images and triangulated within the gate
  std::array<core::Vec3, 68> landmarks{};
  double landmarkReprojPx = 0;             // RMS over both images
  std::vector<Eigen::Vector3f> points[2];  // depth points near the face, per depth camera
  std::vector<float> biasSamples;  // measured depth minus the triangulated landmark's depth (mm)
};

struct EnrollOptions {
  std::size_t minFrames = 30;  // usable frames after rejection
  std::size_t minPoints = 300;
  int rounds = 3;
  std::size_t icpPoints = 800;  // per frame and round (evenly subsampled)
  double maxIcpRmsMm = 1.5;     // a registered frame's point-to-plane RMS
  double minInlierFraction = 0.5;
  double cellMm = 1.0;             // template grid (arc length at 90 mm, and height)
  std::uint32_t minCellCount = 4;  // points a template cell needs
  bool estimateBias = true;
  // Of the face region (as the synthetic subjects' mask: chin to 40 mm above the brows, 10 mm
  // beside the eyes' outer corners); the template has holes at the eyes, the temples and under
  // the jaw, so complete synthetic scans measure 74-80 % (hil.enroll's 720p scan: 74 % on this
  // CI machine, over 75 % where it was written): 0.75 refused good scans. A scan in which the
  // head did not turn is refused by minTurnDeg before this.
  double minCoverage = 0.65;
  double minTurnDeg = 15.0;  // yaw each way from the first frame
  // The non-rigid refinement's schedule (refineAlongNormals, coarse to fine): the membrane's
  // weight against the data term (per edge) from stiffness to endStiffness, correspondences
  // from within refineStartDistanceMm to refineEndDistanceMm. hil.enroll, the true face to the
  // model where the template covers it: 2.92 mm RMS with a fixed 3.0 / 4 mm over 4 iterations
  // (the MakeHuman fit misses a nose or a brow by more than 4 mm: no correspondence there), 0.75
  // mm with this one.
  double stiffness = 12.0;
  double endStiffness = 0.2;
  double refineStartDistanceMm = 20.0, refineEndDistanceMm = 2.0;
  double refineSidewaysMm = 2.0, refineSidewaysRatio = 1.0;
  double anchor = 0.05;  // pull of every displacement towards 0
  int refineIterations = 12;
  FitOptions fit;
};

struct EnrollReport {
  std::size_t framesGiven = 0, framesUsed = 0;
  std::vector<std::pair<std::string, std::size_t>> rejected;  // reason, frames
  double skinBiasMm = 0;
  std::size_t biasSamples = 0;
  double registrationRmsMm = 0;  // median over the used frames of the final ICP RMS
  double templateRmsMm = 0;      // the registered points about their cell's mean (RMS)
  std::size_t templateVertices = 0;
  double yawLeftDeg = 0, yawRightDeg = 0, pitchUpDeg = 0, pitchDownDeg = 0;  // extremes seen
  double fitRmsMm = 0;   // the template to the MakeHuman fit (before the refinement)
  double faceRmsMm = 0;  // the template to the final surface, over template vertices within 5 mm
  double coverage = 0;   // fraction of the face region with template data within 3 mm
  double landmarkMedianMm = 0, landmarkMaxMm = 0;  // triangulated landmarks to the final surface
  double scale = 1;
};

struct EnrollResult {
  phm::HeadModel model;
  EnrollReport report;
  FaceScan scan;  // the template (in the model's S_head) with the landmarks, for a picture
};

// Steps 2 and 3 alone: every frame's head_T_ref (into the head frame of the first frame with
// landmarks: origin at its nasion, S_head axes from its landmarks) and the template there; the
// report's frame counts, rejections, registration and template RMS and range of motion are set.
struct FrameRegistration {
  std::vector<core::Se3> head_T_ref;  // per frame (meaningful where used)
  std::vector<std::uint8_t> used;
  std::vector<double> icpRms;
  std::size_t first = 0;  // the frame that defines the head frame
  FaceScan scan;          // the template's vertices and triangles (landmarks not set)
};
core::Expected<FrameRegistration> registerFaceFrames(std::span<const EnrollFrame> frames,
                                                     const EnrollOptions& options,
                                                     EnrollReport& report);

// Fails with a message that says what is missing: too few frames, no face (no frame with
// landmarks), too few usable frames after rejection, a turn or coverage below the options'.
// `frames` is modified (the bias removed from its points).
core::Expected<EnrollResult> enrollFromFrames(const LinearHead& prior,
                                              std::span<EnrollFrame> frames,
                                              const DepthCameras& cameras,
                                              const std::string& subjectId,
                                              const EnrollOptions& options = {});

// A mesh with every triangle split in four at its edges' midpoints (the shape unchanged).
void subdivide(std::vector<Eigen::Vector3f>& vertices, std::vector<Triangle>& triangles);

// The regularised normal displacement: every vertex moved along its normal by d minimising
//   sum_i w_i (d_i - r_i)^2 + stiffness sum_edges (d_i - d_j)^2 + anchor sum_i d_i^2,
// r_i the distance along the normal to the data's tangent plane at the closest point within
// maxDistanceMm (w_i = 1 there, 0 elsewhere), `iterations` times. Returns the data RMS at the end.
double refineAlongNormals(std::vector<Eigen::Vector3f>& vertices,
                          const std::vector<Triangle>& triangles, const Surface& data,
                          double stiffness, double anchor, int iterations,
                          double maxDistanceMm = 4.0);

// The same, coarse to fine: iteration k of N takes correspondences within a distance and weighs
// the membrane by a stiffness each going geometrically from start to end; a closest point more
// than sidewaysMm + sidewaysRatio * |along the normal| to the side is beyond the data's edge.
struct RefineSchedule {
  int iterations = 4;
  double startStiffness = 3.0, endStiffness = 3.0;
  double startDistanceMm = 4.0, endDistanceMm = 4.0;
  double anchor = 0.05;
  double sidewaysMm = 2.0, sidewaysRatio = 0.0;
};
double refineAlongNormals(std::vector<Eigen::Vector3f>& vertices,
                          const std::vector<Triangle>& triangles, const Surface& data,
                          const RefineSchedule& schedule);

}  // namespace nasion::enroll
