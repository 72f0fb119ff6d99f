#include "nasion/sim/subject/Subject.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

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

  // dlib's own evaluation (no photometric normalisation): the subjects' ground truth must not
  // move with the tracker's landmark settings.
  const bool normalised = detector.normalisation();
  detector.setNormalisation(false);
  const auto faces = detector.detect(a.frontal.view(), 0, 0.0);
  detector.setNormalisation(normalised);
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

}  // namespace nasion::sim
