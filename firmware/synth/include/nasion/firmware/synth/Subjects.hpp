// Synthetic subjects for `nasion synth`: the head scan annotated with its 68 landmarks (dlib run on
// a frontal render of the untextured scan), a frontal face photograph warped onto it through the
// same 68 landmarks, and per-subject variation (tracking/phm/Subject.hpp). Wiring of hal (the
// renderer), tracking/landmarks (dlib) and tracking/phm (geometry, PHM).
#pragma once

#include <string>

#include "nasion/sim/session/Session.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"
#include "nasion/tracking/phm/Subject.hpp"

namespace nasion::synth {

struct Assets {
  std::string headScan;   // LeePerrySmith.glb (CC-BY 3.0, assets/head-scan)
  std::string facePhoto;  // a frontal face photograph (PNG/JPEG); empty: chosen by subject id
  std::string landmarkModel = landmarks::kDefaultModel;
};
// Defaults: the shared head scan; face photographs chosen by subject id.
Assets defaultAssets();

inline constexpr const char* kDlibExampleFaces = "/usr/share/doc/libdlib19.1/examples/faces";

// The photograph (and which of its faces, biggest first) that subject `id` wears: subject 0 the
// public-domain NASA portrait in tests/data/faces; the others cycle through 13 faces of the
// photographs shipped with Debian's dlib (kDlibExampleFaces), when installed.
struct FaceChoice {
  std::string path;
  int face = 0;
};
FaceChoice chooseFace(const Assets& assets, int id);

struct Annotation {
  phm::TriangleMesh scanRas;
  phm::ScanAnnotation scan;
  landmarks::GrayImage frontal;  // the render the landmarks were found in
};

// Renders the scan frontally (a long-focus pinhole camera, Lambert shading), finds the face and its
// 68 landmarks with dlib, and lifts them onto the surface. Errors when no face is found.
core::Expected<Annotation> annotateScan(const phm::TriangleMesh& scan,
                                        landmarks::Detector& detector);

struct SubjectBundle {
  phm::Subject subject;
  sim::SynthHead head;  // what the renderer draws
  // The photograph's 68 landmarks in texture pixels: the TPS warp puts each exactly on the
  // subject's landmark of the same index.
  std::array<Eigen::Vector2f, phm::kLandmarkCount> textureLandmarks{};
  FaceChoice face;
};

// Builds subject `id` from the assets. The detector is reused (loading it takes about 1 s).
core::Expected<SubjectBundle> makeSubject(const Assets& assets, int id,
                                          landmarks::Detector& detector);

}  // namespace nasion::synth
