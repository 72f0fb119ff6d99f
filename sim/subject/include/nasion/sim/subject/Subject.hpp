// Synthetic subjects: a head scan turned into personalized head models of distinct people, with
// everything the renderer needs to draw them and the ground truth the evaluation needs.
//
// The scan (assets/head-scan) is annotated once with its 68 Multi-PIE landmarks: dlib's detector
// run on a frontal render of the untextured scan, each point lifted onto the surface through the
// rasteriser's visibility buffer. A frontal face photograph is warped onto the face by a
// thin-plate spline that puts the photograph's 68 landmarks exactly on the scan's. Subjects differ
// by a deterministic function of their id: overall size (outer-eye-corner width, adult range),
// width/depth/height proportions, smooth local shape bumps, skin tone and the photograph they
// wear. Named points are placed on the subject's own surface: nasion (landmark 27), inion and the
// preauricular points by ray casts, and the 10-20 EEG positions by the standard arc-length
// construction (sim/README.md, tracking/phm/README.md).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nasion/sim/raster/Shade.hpp"
#include "nasion/sim/subject/Mesh.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"
#include "nasion/tracking/phm/Gltf.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::sim {

struct Assets {
  std::string headScan;   // LeePerrySmith.glb (CC-BY 3.0, assets/head-scan)
  std::string facePhoto;  // a frontal face photograph (PNG/JPEG); empty: chosen by subject id
  std::string landmarkModel = landmarks::kDefaultModel;
};
// Defaults: the repository's head scan; face photographs chosen by subject id.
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

// The scan's 68 landmarks located on it (surface points) and the scan's per-vertex position in
// the frontal render they were found in.
struct ScanAnnotation {
  std::array<SurfacePoint, phm::kLandmarkCount> landmarks{};
  std::vector<Eigen::Vector2f> frontalUv;                         // per vertex, frontal render px
  std::array<Eigen::Vector2f, phm::kLandmarkCount> landmarkUv{};  // landmarks in the frontal render
};

struct Annotation {
  phm::TriangleMesh scanRas;  // the scan in S_head axes (RAS), its own units
  ScanAnnotation scan;
  landmarks::GrayImage frontal;  // the render the landmarks were found in
};

// Renders the scan frontally (a long-focus pinhole camera, Lambert shading), finds the face and its
// 68 landmarks with dlib, and lifts them onto the surface. Errors when no face is found.
core::Expected<Annotation> annotateScan(const phm::TriangleMesh& scan,
                                        landmarks::Detector& detector);

// What the face photograph gives a subject.
struct SubjectLookInput {
  std::array<Eigen::Vector2f, phm::kLandmarkCount> photoLandmarks{};  // px in the photograph
  int photoWidth = 0, photoHeight = 0;
  Eigen::Vector3f skinRgb{200, 160, 140};  // mean skin color of the photograph, 0..255
  Eigen::Vector3f hairRgb{110, 80, 50};
};

struct Subject {
  int id = 0;
  phm::HeadModel model;  // the PHM: head only (above the neck), face mask, landmarks, named points
  // The render mesh: head, neck and shoulders, S_head mm.
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<Triangle> triangles;
  std::vector<float> headWeight;         // 1: moves with the head; 0: with the torso
  std::vector<Eigen::Vector2f> photoUv;  // photograph px
  std::vector<float> photoWeight;        // 0..1
  std::vector<Eigen::Vector3f> albedo;   // RGB 0..255 where photoWeight < 1
  std::array<SurfacePoint, phm::kLandmarkCount> landmarks{};
  float tone = 1.0f;  // skin-tone gain of this subject: applies to the photograph as well
  // The photograph the face wears, cropped to the face and its surroundings, tone applied: the
  // texture the renderer samples at photoUv.
  RgbImage photo;
  // The photograph's 68 landmarks in photo px: the warp puts each exactly on the subject's
  // landmark of the same index.
  std::array<Eigen::Vector2f, phm::kLandmarkCount> photoLandmarks{};
  FaceChoice face;
};

// The subject's geometry, PHM and per-vertex look from the annotated scan (in RAS axes) and the
// photograph's landmarks; `photo`, `photoLandmarks` and `face` are left to the caller.
core::Expected<Subject> buildSubject(const phm::TriangleMesh& scanRas,
                                     const ScanAnnotation& annotation, const SubjectLookInput& look,
                                     int id);

// Builds subject `id` from the assets. The detector is reused (loading it takes about 1 s).
core::Expected<Subject> makeSubject(const Assets& assets, int id, landmarks::Detector& detector);

}  // namespace nasion::sim
