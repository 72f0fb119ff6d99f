// A complete head model from a measured face: the MakeHuman head fitted to the face surface (a
// similarity transform and the weights, with a prior), then annotated as a PHM
// (tracking/phm/README.md): S_head from the landmarks, the 68 landmarks put on the fitted
// surface, nasion, inion, lpa, rpa, the face mask, the 10-20 positions on the fitted scalp, and a
// PROV section. The scalp is never measured: it is the prior's, scaled and shaped by the face.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/enroll/MakeHuman.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::enroll {

struct FaceScan {
  std::vector<Eigen::Vector3f> vertices;  // the face surface, any frame, mm
  std::vector<Triangle> triangles;
  std::array<core::Vec3, phm::kLandmarkCount> landmarks{};  // dlib's 68, same frame
};

struct FaceFitReport {
  SimilarityFit fit;
  double faceRmsMm = 0;     // the scan's vertices to the fitted surface, RMS over those within 5 mm
  double faceCoverage = 0;  // fraction of the scan's vertices within 5 mm of the fit
  core::Se3 head_T_scan;    // S_head from the scan's frame (nasion origin, RAS from landmarks)
};

struct FaceFitResult {
  phm::HeadModel model;
  FaceFitReport report;
};

// S_head from the 68 landmarks: origin at landmark 27 (the nasion, as the synthetic subjects),
// x from the subject's left eye (landmarks 42-47) to the right (36-41), z from the mouth (48-67)
// up to the eyes, orthogonalised, y = z x x (anterior).
core::Se3 headFrameFromLandmarks(const std::array<core::Vec3, phm::kLandmarkCount>& lm);

// The annotation of a head surface in S_head (m.vertices and m.triangles given): its normals, the
// face mask (the vertices within 3 mm of `data`), the landmarks `lm` (S_head) put on the surface,
// nasion, inion, lpa and rpa (as the synthetic subjects place them), the 10-20 positions.
core::Status annotateHead(phm::HeadModel& m, const std::array<core::Vec3, phm::kLandmarkCount>& lm,
                          const Surface& data);

core::Expected<FaceFitResult> fitHeadToFace(const LinearHead& prior, const FaceScan& scan,
                                            const std::string& subjectId,
                                            const FitOptions& options = {});

}  // namespace nasion::enroll
