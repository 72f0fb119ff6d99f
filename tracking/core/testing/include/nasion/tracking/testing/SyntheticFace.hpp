// A synthetic face and rig for tracking/'s unit tests: a smooth face-like surface (S_head: RAS,
// mm, nasion near the origin) as a triangle mesh with normals, a rig of two color and two NFOV
// depth cameras (355 mm baseline, as the product's), and exact depth renders of the mesh at a
// pose. Enough for the depth term, the fused solve and the tracker's decisions; the rendered
// sessions of sim/ (outside tracking/) are for the hil tests.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "nasion/tracking/core/View.hpp"

namespace nasion::core::test {

// The face's front surface: y (anterior, mm) over (x right, z up): an ellipsoidal cap, a nose
// and a brow ridge; defined on the ellipse (x / 70)^2 + ((z + 35) / 90)^2 <= 1.
inline double faceHeight(double x, double z) noexcept {
  const double cap = 1.0 - (x / 85) * (x / 85) - ((z + 35) / 115) * ((z + 35) / 115);
  const double nose =
      18.0 * std::exp(-0.5 * (x / 10) * (x / 10) - 0.5 * ((z + 30) / 16) * ((z + 30) / 16));
  const double brow =
      5.0 * std::exp(-0.5 * ((z + 2) / 7) * ((z + 2) / 7) - 0.5 * (x / 40) * (x / 40));
  return 60.0 * (std::sqrt(std::max(0.0, cap)) - 1.0) + 20.0 + nose + brow;
}
inline bool onFaceDomain(double x, double z) noexcept {
  return (x / 70) * (x / 70) + ((z + 35) / 90) * ((z + 35) / 90) <= 1.0;
}
inline Vec3 facePoint(double x, double z) noexcept {
  return {x, faceHeight(x, z), z};
}
inline Vec3 faceNormal(double x, double z) noexcept {
  constexpr double kStep = 1e-4;
  const double dx = (faceHeight(x + kStep, z) - faceHeight(x - kStep, z)) / (2 * kStep);
  const double dz = (faceHeight(x, z + kStep) - faceHeight(x, z - kStep)) / (2 * kStep);
  return Vec3(-dx, 1.0, -dz).normalized();  // anterior: out of the face
}

struct FaceMesh {
  std::vector<Vec3> vertices, normals;  // S_head, mm; unit normals
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::array<Vec3, 68> landmarks{};  // 68 points spread over the surface, S_head
};

// The surface sampled on a square grid of spacingMm.
inline FaceMesh syntheticFace(double spacingMm = 2.0) {
  FaceMesh m;
  const int nx = static_cast<int>(140 / spacingMm) + 1, nz = static_cast<int>(180 / spacingMm) + 1;
  std::vector<std::int64_t> index(static_cast<std::size_t>(nx) * nz, -1);
  for (int i = 0; i < nx; ++i) {
    for (int k = 0; k < nz; ++k) {
      const double x = -70 + i * spacingMm, z = -125 + k * spacingMm;
      if (!onFaceDomain(x, z)) continue;
      index[static_cast<std::size_t>(i) * nz + k] = static_cast<std::int64_t>(m.vertices.size());
      m.vertices.push_back(facePoint(x, z));
      m.normals.push_back(faceNormal(x, z));
    }
  }
  const auto at = [&](int i, int k) { return index[static_cast<std::size_t>(i) * nz + k]; };
  for (int i = 0; i + 1 < nx; ++i) {
    for (int k = 0; k + 1 < nz; ++k) {
      const std::int64_t a = at(i, k), b = at(i + 1, k), c = at(i, k + 1), d = at(i + 1, k + 1);
      if (a < 0 || b < 0 || c < 0 || d < 0) continue;
      m.triangles.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b),
                             static_cast<std::uint32_t>(d)});
      m.triangles.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(d),
                             static_cast<std::uint32_t>(c)});
    }
  }
  for (std::size_t i = 0; i < m.landmarks.size(); ++i) {
    const double t = static_cast<double>(i);
    m.landmarks[i] = facePoint(50.0 * std::sin(1.7 * t), -35.0 + 60.0 * std::cos(2.3 * t));
  }
  return m;
}

// The face as a head model: a phm::HeadModel (or anything with its fields; a template, so that
// this header does not depend on tracking/phm), every vertex in the face mask.
template <class HeadModel>
HeadModel headModel(const FaceMesh& mesh) {
  HeadModel m;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    m.vertices.push_back(mesh.vertices[i].cast<float>());
    m.normals.push_back(mesh.normals[i].cast<float>());
  }
  m.triangles = mesh.triangles;
  m.faceMask.assign(mesh.vertices.size(), 1);
  m.landmarks = mesh.landmarks;
  return m;
}

// The rig: S_ref is color camera 0; color camera 1 is 355 mm to its right; each depth camera
// sits 32 mm to the left of its color camera, tilted 6 deg. 1080p color (f 900 px) and NFOV
// unbinned depth (640x576, f 504 px), no lens distortion.
struct SyntheticRig {
  View color[2];
  View depth[2];
};
inline SyntheticRig syntheticRig() {
  SyntheticRig r;
  for (int d = 0; d < 2; ++d) {
    const double x = d == 0 ? 0.0 : 355.0;
    View& c = r.color[d];
    c.K.fx = c.K.fy = 900;
    c.K.cx = 959.5;
    c.K.cy = 539.5;
    c.K.width = 1920;
    c.K.height = 1080;
    c.cam_T_ref = Se3(Quat::Identity(), Vec3(-x, 0, 0));
    View& v = r.depth[d];
    v.K.fx = v.K.fy = 504;
    v.K.cx = 319.5;
    v.K.cy = 287.5;
    v.K.width = 640;
    v.K.height = 576;
    v.cam_T_ref = Se3(expSo3(Vec3(6.0 * 3.14159265358979 / 180.0, 0, 0)), Vec3::Zero()) *
                  Se3(Quat::Identity(), Vec3(-(x - 32.0), 0, 0));
  }
  return r;
}

// A head facing the rig (its anterior axis towards -z of S_ref, superior towards -y) at tMm,
// turned by yawRad about its own superior axis.
inline Se3 facingRig(const Vec3& tMm, double yawRad = 0.0) {
  Mat3 R;
  R << -1, 0, 0, 0, 0, -1, 0, -1, 0;
  return Se3(R, tMm) * Se3(expSo3(Vec3(0, 0, yawRad)), Vec3::Zero());
}

// T moved by 4 mm and turned by 2 deg about the head's own origin: a start for the solvers.
inline Se3 perturbedAboutHead(const Se3& T) {
  Vec6 d;
  d << Vec3(2.5, -2.0, 2.4), Vec3(0.02, -0.018, 0.015);
  return T * Se3::exp(d);
}

// The depth image of the mesh at ref_T_head seen by a distortion-free view: per pixel, the depth
// (mm along the optical axis, rounded to whole mm) of the nearest triangle its ray hits; 0 where
// it hits none. biasMm lengthens every reading along its ray (time of flight reads long on skin).
inline std::vector<std::uint16_t> renderDepth(const FaceMesh& mesh, const View& view,
                                              const Se3& ref_T_head, double biasMm = 0.0) {
  const Intrinsics& K = view.K;
  std::vector<double> z(static_cast<std::size_t>(K.width) * K.height,
                        std::numeric_limits<double>::infinity());
  const Se3 cam_T_head = view.cam_T_ref * ref_T_head;
  for (const auto& t : mesh.triangles) {
    const Vec3 p[3] = {cam_T_head * mesh.vertices[t[0]], cam_T_head * mesh.vertices[t[1]],
                       cam_T_head * mesh.vertices[t[2]]};
    if (p[0].z() <= 0 || p[1].z() <= 0 || p[2].z() <= 0) continue;
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    for (const Vec3& q : p) {
      u0 = std::min(u0, K.fx * q.x() / q.z() + K.cx);
      u1 = std::max(u1, K.fx * q.x() / q.z() + K.cx);
      v0 = std::min(v0, K.fy * q.y() / q.z() + K.cy);
      v1 = std::max(v1, K.fy * q.y() / q.z() + K.cy);
    }
    const Vec3 e1 = p[1] - p[0], e2 = p[2] - p[0];
    for (int y = std::max(0, static_cast<int>(std::floor(v0)));
         y <= std::min(K.height - 1, static_cast<int>(std::ceil(v1))); ++y) {
      for (int x = std::max(0, static_cast<int>(std::floor(u0)));
           x <= std::min(K.width - 1, static_cast<int>(std::ceil(u1))); ++x) {
        // Moeller-Trumbore with the ray (X/Z, Y/Z, 1): its parameter is the depth.
        const Vec3 d((x - K.cx) / K.fx, (y - K.cy) / K.fy, 1.0);
        const Vec3 h = d.cross(e2);
        const double a = e1.dot(h);
        if (std::abs(a) < 1e-12) continue;
        const Vec3 s = -p[0];
        const double b1 = s.dot(h) / a;
        const Vec3 q = s.cross(e1);
        const double b2 = d.dot(q) / a;
        if (b1 < 0 || b2 < 0 || b1 + b2 > 1) continue;
        const double depth = e2.dot(q) / a;
        double& best = z[static_cast<std::size_t>(y) * K.width + x];
        if (depth > 0 && depth < best) best = depth;
      }
    }
  }
  std::vector<std::uint16_t> out(z.size(), 0);
  for (int y = 0; y < K.height; ++y) {
    for (int x = 0; x < K.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * K.width + x;
      if (!std::isfinite(z[i])) continue;
      const double rayLength = Vec3((x - K.cx) / K.fx, (y - K.cy) / K.fy, 1.0).norm();
      out[i] = static_cast<std::uint16_t>(std::lround(z[i] + biasMm / rayLength));
    }
  }
  return out;
}

}  // namespace nasion::core::test
