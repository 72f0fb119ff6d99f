#include "nasion/sim/subject/Subject.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

namespace nasion::sim {

namespace {

core::Se3 frontalCamera(const phm::TriangleMesh& m, double& focal, int& size) {
  // Nose tip: the most anterior vertex in the upper half of the scan.
  float zMin = 1e30f, zMax = -1e30f;
  for (const auto& p : m.positions) {
    zMin = std::min(zMin, p.z());
    zMax = std::max(zMax, p.z());
  }
  Eigen::Vector3f tip(0, -1e30f, 0);
  for (const auto& p : m.positions) {
    if (p.z() > 0.5f * (zMin + zMax) && p.y() > tip.y()) tip = p;
  }
  const double extent = zMax - zMin;
  const double distance = 6.0 * extent;
  size = 800;
  // The face (about a quarter of the scan's height) spans about half the image.
  focal = 0.5 * size / (0.3 * extent) * distance;
  core::Mat3 R;
  R << -1, 0, 0, 0, 0, -1, 0, -1, 0;  // RAS -> camera looking at the face
  const core::Vec3 target(tip.x(), tip.y(), tip.z() - 0.05 * extent);
  const core::Vec3 t = -(R * target) + core::Vec3(0, 0, distance);
  return core::Se3(R, t);
}
}  // namespace

Assets defaultAssets() {
  Assets a;
  a.headScan = std::string(NASION_ASSETS_DIR) + "/head-scan/LeePerrySmith.glb";
  return a;
}

core::Expected<Annotation> annotateScan(const phm::TriangleMesh& scan,
                                        landmarks::Detector& detector) {
  Annotation a;
  a.scanRas = scanToRas(scan);
  const auto& m = a.scanRas;
  if (m.positions.empty()) return core::makeError("head scan: no vertices");
  double focal = 0;
  int size = 0;
  const core::Se3 cam_T_head = frontalCamera(m, focal, size);
  core::Intrinsics K;
  K.fx = K.fy = focal;
  K.cx = K.cy = 0.5 * (size - 1);
  K.width = K.height = size;
  K.metricRadius = 10.0;

  std::vector<Eigen::Vector3f> pts(m.positions.size()), nrm(m.positions.size());
  const Eigen::Matrix3f R = cam_T_head.rotationMatrix().cast<float>();
  const Eigen::Vector3f t = cam_T_head.translation().cast<float>();
  const auto normals =
      m.normals.size() == m.positions.size() ? m.normals : vertexNormals(m.positions, m.triangles);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts[i] = R * m.positions[i] + t;
    nrm[i] = R * normals[i];
  }
  // The scan's units are small; the rasteriser's near plane is 50 units: scale the camera frame.
  const float unit = 1000.0f / static_cast<float>(pts[0].z());
  for (auto& p : pts) p *= unit;
  Rasterizer r(size, size, pts.size());
  r.draw(pts, m.triangles, 0, K);
  a.scan.frontalUv.assign(r.projected().begin(), r.projected().end());

  const std::vector<Eigen::Vector3f> gray(m.positions.size(), Eigen::Vector3f(175, 160, 150));
  MeshLook look{m.triangles, nrm, gray, {}, {}, nullptr};
  Lighting light;
  light.towardLight = Eigen::Vector3f(-0.2f, -0.35f, -0.9f).normalized();
  light.ambient = 0.35f;
  light.diffuse = 0.75f;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(size) * size * 3, 70);
  shade(r, {&look, 1}, light, rgb.data());
  a.frontal.width = a.frontal.height = size;
  a.frontal.pixels.resize(static_cast<std::size_t>(size) * size);
  for (std::size_t i = 0; i < a.frontal.pixels.size(); ++i)
    a.frontal.pixels[i] = static_cast<std::uint8_t>(
        (299 * rgb[3 * i] + 587 * rgb[3 * i + 1] + 114 * rgb[3 * i + 2]) / 1000);

  const auto faces = detector.detect(a.frontal.view(), 0, 0.0);
  if (faces.empty())
    return core::makeError("head scan: the landmark detector found no face in the frontal render");
  const landmarks::Face& f = faces[0];
  for (std::size_t i = 0; i < phm::kLandmarkCount; ++i) {
    const int x = std::clamp(static_cast<int>(std::lround(f.points[i].x)), 0, size - 1);
    const int y = std::clamp(static_cast<int>(std::lround(f.points[i].y)), 0, size - 1);
    const std::size_t px = static_cast<std::size_t>(y) * size + x;
    const std::int32_t id = r.surface()[px];
    if (id == kNoSurface)
      return core::makeError("head scan: landmark " + std::to_string(i) + " is off the surface");
    // The surface point under the landmark's own (sub-pixel) position: barycentrics of that pixel
    // are close enough (the render's pixel is about 0.2 mm of face).
    a.scan.landmarks[i] = {surfaceTriangle(id), r.bary1()[px], r.bary2()[px]};
    const Eigen::Vector3f p = pointOn(m.positions, m.triangles, a.scan.landmarks[i]);
    core::Vec2 uv;
    core::project(K, (cam_T_head * p.cast<double>()) * static_cast<double>(unit), uv);
    a.scan.landmarkUv[i] = uv.cast<float>();
  }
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
  auto faces = detector.detect(photoGray->view(), 1);
  // Biggest faces first (sharpest texture), ties by position: a fixed order for a fixed image.
  std::sort(faces.begin(), faces.end(), [](const landmarks::Face& a, const landmarks::Face& b) {
    if (std::abs(a.box.width - b.box.width) > 1.0f) return a.box.width > b.box.width;
    return a.box.y != b.box.y ? a.box.y < b.box.y : a.box.x < b.box.x;
  });
  if (faces.size() <= static_cast<std::size_t>(choice.face))
    return core::makeError(choice.path + ": face " + std::to_string(choice.face) +
                           " not found in the photograph");
  landmarks::Face f = faces[static_cast<std::size_t>(choice.face)];
  // Crop to the face and its surroundings (hair, ears): the texture the renderer samples.
  const int cx0 = std::max(0, static_cast<int>(f.box.x - 0.9f * f.box.width));
  const int cy0 = std::max(0, static_cast<int>(f.box.y - 1.1f * f.box.height));
  const int cx1 = std::min(photoFull->width, static_cast<int>(f.box.x + 1.9f * f.box.width));
  const int cy1 = std::min(photoFull->height, static_cast<int>(f.box.y + 1.9f * f.box.height));
  landmarks::RgbImage photoCrop;
  photoCrop.width = cx1 - cx0;
  photoCrop.height = cy1 - cy0;
  photoCrop.pixels.resize(static_cast<std::size_t>(photoCrop.width) * photoCrop.height * 3);
  for (int y = 0; y < photoCrop.height; ++y)
    std::memcpy(
        &photoCrop.pixels[static_cast<std::size_t>(y) * photoCrop.width * 3],
        &photoFull->pixels[(static_cast<std::size_t>(y + cy0) * photoFull->width + cx0) * 3],
        static_cast<std::size_t>(photoCrop.width) * 3);
  for (auto& p : f.points) {
    p.x -= static_cast<float>(cx0);
    p.y -= static_cast<float>(cy0);
  }
  const landmarks::RgbImage* photo = &photoCrop;

  SubjectLookInput look;
  look.photoWidth = photo->width;
  look.photoHeight = photo->height;
  for (std::size_t i = 0; i < phm::kLandmarkCount; ++i)
    look.photoLandmarks[i] = {f.points[i].x, f.points[i].y};
  // Skin: the cheeks (between landmarks 1-3-31 and 15-13-35); hair: above the brows.
  const auto mean = [&](float cx, float cy, float r) {
    Eigen::Vector3f s = Eigen::Vector3f::Zero();
    int n = 0;
    for (int y = static_cast<int>(cy - r); y <= static_cast<int>(cy + r); ++y) {
      for (int x = static_cast<int>(cx - r); x <= static_cast<int>(cx + r); ++x) {
        if (x < 0 || y < 0 || x >= photo->width || y >= photo->height) continue;
        const std::uint8_t* p =
            &photo->pixels[(static_cast<std::size_t>(y) * photo->width + x) * 3];
        s += Eigen::Vector3f(p[0], p[1], p[2]);
        ++n;
      }
    }
    return n ? Eigen::Vector3f(s / static_cast<float>(n)) : Eigen::Vector3f(180, 140, 120);
  };
  const auto P = [&](int i) {
    return Eigen::Vector2f(f.points[static_cast<std::size_t>(i)].x,
                           f.points[static_cast<std::size_t>(i)].y);
  };
  const float faceW = (P(16) - P(0)).norm();
  const Eigen::Vector2f cheekL = (P(2) + P(31)) * 0.5f, cheekR = (P(14) + P(35)) * 0.5f;
  look.skinRgb = 0.5f * (mean(cheekL.x(), cheekL.y(), 0.05f * faceW) +
                         mean(cheekR.x(), cheekR.y(), 0.05f * faceW));
  const Eigen::Vector2f brow = (P(19) + P(24)) * 0.5f;
  const Eigen::Vector2f up = (brow - P(8)).normalized();
  const Eigen::Vector2f hairAt = brow + up * (0.55f * faceW);
  look.hairRgb = mean(hairAt.x(), hairAt.y(), 0.06f * faceW);

  auto subject = buildSubject(ann->scanRas, ann->scan, look, id);
  if (!subject.ok()) return subject.error();
  Subject subj = std::move(subject.value());
  subj.photo.width = photo->width;
  subj.photo.height = photo->height;
  subj.photo.rgb = photo->pixels;
  for (auto& v : subj.photo.rgb)
    v = static_cast<std::uint8_t>(
        std::clamp(static_cast<float>(v) * subj.tone + 0.5f, 0.0f, 255.0f));
  subj.photoLandmarks = look.photoLandmarks;
  subj.face = choice;
  return subj;
}

}  // namespace nasion::sim
