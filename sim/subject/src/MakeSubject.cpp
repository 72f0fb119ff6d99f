#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "nasion/sim/subject/Subject.hpp"

namespace nasion::sim {

namespace {

// Face `choice.face` of the photograph, biggest faces first (the sharpest texture), ties by
// position: a fixed order for a fixed image.
core::Expected<landmarks::Face> findFace(const landmarks::GrayImage& photo,
                                         const FaceChoice& choice, landmarks::Detector& detector) {
  // dlib's own evaluation, as for the scan (Annotate.cpp): the texture's landmarks are truth.
  const bool normalised = detector.normalisation();
  detector.setNormalisation(false);
  auto faces = detector.detect(photo.view(), 1);
  detector.setNormalisation(normalised);
  std::sort(faces.begin(), faces.end(), [](const landmarks::Face& a, const landmarks::Face& b) {
    if (std::abs(a.box.width - b.box.width) > 1.0f) return a.box.width > b.box.width;
    return a.box.y != b.box.y ? a.box.y < b.box.y : a.box.x < b.box.x;
  });
  if (faces.size() <= static_cast<std::size_t>(choice.face))
    return core::makeError(choice.path + ": face " + std::to_string(choice.face) +
                           " not found in the photograph");
  return faces[static_cast<std::size_t>(choice.face)];
}

// The photograph cropped to the face and its surroundings (hair, ears): the texture the renderer
// samples. The face's points move into the crop.
landmarks::RgbImage cropToFace(const landmarks::RgbImage& full, landmarks::Face& f) {
  const int cx0 = std::max(0, static_cast<int>(f.box.x - 0.9f * f.box.width));
  const int cy0 = std::max(0, static_cast<int>(f.box.y - 1.1f * f.box.height));
  const int cx1 = std::min(full.width, static_cast<int>(f.box.x + 1.9f * f.box.width));
  const int cy1 = std::min(full.height, static_cast<int>(f.box.y + 1.9f * f.box.height));
  landmarks::RgbImage crop;
  crop.width = cx1 - cx0;
  crop.height = cy1 - cy0;
  crop.pixels.resize(static_cast<std::size_t>(crop.width) * crop.height * 3);
  for (int y = 0; y < crop.height; ++y)
    std::memcpy(&crop.pixels[static_cast<std::size_t>(y) * crop.width * 3],
                &full.pixels[(static_cast<std::size_t>(y + cy0) * full.width + cx0) * 3],
                static_cast<std::size_t>(crop.width) * 3);
  for (auto& p : f.points) {
    p.x -= static_cast<float>(cx0);
    p.y -= static_cast<float>(cy0);
  }
  return crop;
}

// Mean color of the photograph in the square of half-size r px around (cx, cy).
Eigen::Vector3f meanColor(const landmarks::RgbImage& photo, float cx, float cy, float r) {
  Eigen::Vector3f s = Eigen::Vector3f::Zero();
  int n = 0;
  for (int y = static_cast<int>(cy - r); y <= static_cast<int>(cy + r); ++y) {
    for (int x = static_cast<int>(cx - r); x <= static_cast<int>(cx + r); ++x) {
      if (x < 0 || y < 0 || x >= photo.width || y >= photo.height) continue;
      const std::uint8_t* p = &photo.pixels[(static_cast<std::size_t>(y) * photo.width + x) * 3];
      s += Eigen::Vector3f(p[0], p[1], p[2]);
      ++n;
    }
  }
  return n ? Eigen::Vector3f(s / static_cast<float>(n)) : Eigen::Vector3f(180, 140, 120);
}

// What the photograph gives a subject: its size, its landmarks, the skin color (the cheeks,
// between landmarks 1-3-31 and 15-13-35) and the hair color (above the brows).
SubjectLookInput lookFromPhoto(const landmarks::RgbImage& photo, const landmarks::Face& f) {
  SubjectLookInput look;
  look.photoWidth = photo.width;
  look.photoHeight = photo.height;
  for (std::size_t i = 0; i < phm::kLandmarkCount; ++i)
    look.photoLandmarks[i] = {f.points[i].x, f.points[i].y};
  const auto P = [&](int i) {
    return Eigen::Vector2f(f.points[static_cast<std::size_t>(i)].x,
                           f.points[static_cast<std::size_t>(i)].y);
  };
  const float faceW = (P(16) - P(0)).norm();
  const Eigen::Vector2f cheekL = (P(2) + P(31)) * 0.5f, cheekR = (P(14) + P(35)) * 0.5f;
  look.skinRgb = 0.5f * (meanColor(photo, cheekL.x(), cheekL.y(), 0.05f * faceW) +
                         meanColor(photo, cheekR.x(), cheekR.y(), 0.05f * faceW));
  const Eigen::Vector2f brow = (P(19) + P(24)) * 0.5f;
  const Eigen::Vector2f up = (brow - P(8)).normalized();
  const Eigen::Vector2f hairAt = brow + up * (0.55f * faceW);
  look.hairRgb = meanColor(photo, hairAt.x(), hairAt.y(), 0.06f * faceW);
  return look;
}

}  // namespace

Assets defaultAssets() {
  Assets a;
  a.headScan = std::string(NASION_ASSETS_DIR) + "/head-scan/LeePerrySmith.glb";
  return a;
}

FaceChoice chooseFace(const Assets& assets, int id) {
  if (!assets.facePhoto.empty()) return {assets.facePhoto, 0};
  // Subject 0 wears the public-domain NASA portrait in the repository; the others cycle through
  // the faces in the photographs Debian's dlib package ships (libdlib19.1 examples), when present.
  std::vector<FaceChoice> choices = {
      {std::string(NASION_SOURCE_DIR) + "/tests/data/faces/astronaut.png", 0}};
  const std::string dir = std::string(kDlibExampleFaces);
  if (std::ifstream(dir + "/bald_guys.jpg").good()) {
    choices.push_back({dir + "/Tom_Cruise_avp_2014_4.jpg", 0});
    for (int k = 0; k < 12; ++k) choices.push_back({dir + "/bald_guys.jpg", k});
  }
  return choices[static_cast<std::size_t>(id) % choices.size()];
}

core::Expected<Subject> makeSubject(const Assets& assets, int id, landmarks::Detector& detector) {
  auto scan = phm::loadGlb(assets.headScan);
  if (!scan.ok()) return scan.error();
  auto ann = annotateScan(scan.value(), detector);
  if (!ann.ok()) return ann.error();
  const FaceChoice choice = chooseFace(assets, id);
  auto photoGray = landmarks::loadGray(choice.path);
  if (!photoGray.ok()) return photoGray.error();
  auto photoFull = landmarks::loadRgb(choice.path);
  if (!photoFull.ok()) return photoFull.error();
  auto face = findFace(photoGray.value(), choice, detector);
  if (!face.ok()) return face.error();
  landmarks::Face f = face.value();
  const landmarks::RgbImage photo = cropToFace(photoFull.value(), f);
  const SubjectLookInput look = lookFromPhoto(photo, f);

  auto subject = buildSubject(ann->scanRas, ann->scan, look, id);
  if (!subject.ok()) return subject.error();
  Subject subj = std::move(subject.value());
  // The photograph with the subject's skin tone: the texture the renderer samples.
  subj.photo.width = photo.width;
  subj.photo.height = photo.height;
  subj.photo.rgb = photo.pixels;
  for (auto& v : subj.photo.rgb)
    v = static_cast<std::uint8_t>(
        std::clamp(static_cast<float>(v) * subj.tone + 0.5f, 0.0f, 255.0f));
  subj.photoLandmarks = look.photoLandmarks;
  subj.face = choice;
  return subj;
}

}  // namespace nasion::sim
