#include "nasion/sim/session/Device.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>
#include <vector>

#include "nasion/sim/raster/Shade.hpp"
#include "nasion/sim/scene/Scene.hpp"
#include "nasion/sim/sensor/Sensor.hpp"

namespace nasion::sim {

namespace {

using core::Se3;
using core::Vec3;

struct Affine {
  Eigen::Matrix3f R;
  Eigen::Vector3f t;
  explicit Affine(const Se3& T)
      : R(T.rotationMatrix().cast<float>()), t(T.translation().cast<float>()) {}
};

// Unit viewing rays of every pixel of K, from an exact unprojection every `step` pixels and
// bilinear interpolation between (rays vary smoothly; the error is far below 1e-4 rad). Pixels
// outside the lens model get a zero vector; the others z = 1 (not yet normalised).
std::vector<Eigen::Vector3f> viewingRays(const core::Intrinsics& K, int step) {
  const int gw = (K.width + step - 1) / step + 1, gh = (K.height + step - 1) / step + 1;
  std::vector<Eigen::Vector3f> grid(static_cast<std::size_t>(gw) * gh, Eigen::Vector3f::Zero());
  for (int gy = 0; gy < gh; ++gy) {
    for (int gx = 0; gx < gw; ++gx) {
      core::Vec2 xy;
      if (core::unprojectNormalized(K, core::Vec2(gx * step, gy * step), xy))
        grid[static_cast<std::size_t>(gy) * gw + gx] =
            Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), 1.0f);
    }
  }
  std::vector<Eigen::Vector3f> out(static_cast<std::size_t>(K.width) * K.height,
                                   Eigen::Vector3f::Zero());
  for (int y = 0; y < K.height; ++y) {
    for (int x = 0; x < K.width; ++x) {
      const int gx = x / step, gy = y / step;
      const float fx = static_cast<float>(x - gx * step) / static_cast<float>(step);
      const float fy = static_cast<float>(y - gy * step) / static_cast<float>(step);
      const auto& a = grid[static_cast<std::size_t>(gy) * gw + gx];
      const auto& b = grid[static_cast<std::size_t>(gy) * gw + gx + 1];
      const auto& c = grid[static_cast<std::size_t>(gy + 1) * gw + gx];
      const auto& d = grid[static_cast<std::size_t>(gy + 1) * gw + gx + 1];
      if (a.z() == 0 || b.z() == 0 || c.z() == 0 || d.z() == 0) continue;
      out[static_cast<std::size_t>(y) * K.width + x] =
          (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
    }
  }
  return out;
}

// Mesh ids in the rasterisers: the subject, then the occluders.
constexpr int kSubjectMesh = 0;
int occluderMesh(Occlusion::Kind kind) noexcept {
  return kind == Occlusion::Kind::Hand ? 1 : 2;
}

}  // namespace

struct DeviceRenderer::Impl {
  // An occluder's mesh and its vertices in the camera frame of the current render.
  struct Occluder {
    OccluderMesh mesh;
    std::vector<Eigen::Vector3f> pts, nrm;
    explicit Occluder(Occlusion::Kind kind)
        : mesh(makeOccluder(kind)), pts(mesh.positions.size()), nrm(mesh.positions.size()) {}
  };

  const SessionOptions& o;
  const Subject& subject;
  int device;
  core::Intrinsics Kc, Kd;
  Se3 colorTref, depthTcolor, depthTref;
  Rasterizer colorR, depthR;
  std::vector<Eigen::Vector3f> pts, nrm;  // the subject's vertices, per render
  Occluder occluders[2] = {Occluder(Occlusion::Kind::Hand), Occluder(Occlusion::Kind::Operator)};
  std::vector<std::uint8_t> background[4];  // the empty wall, four noisy variants
  std::vector<std::uint8_t> rgb;
  MotionBlur blur;
  std::vector<Eigen::Vector3f> depthRay;  // unit ray per depth pixel (zero: outside the lens model)
  std::vector<float> wallDepth;           // mm, 0 invalid
  std::vector<float> clean;               // depth before noise
  std::vector<float> cosInc;
  std::vector<std::uint8_t> skin;
  std::vector<std::uint16_t> depth, ir;

  Impl(const Rig& rig, int dev, const SessionOptions& opt, const Subject& s)
      : o(opt),
        subject(s),
        device(dev),
        Kc(core::colorModeIntrinsics(rig.device[dev].color, opt.color).value()),
        Kd(core::depthModeIntrinsics(rig.device[dev].depth, core::DepthMode::NfovUnbinned).value()),
        colorTref(dev == 0 ? Se3() : rig.calibration.ref_T_sub.inverse()),
        depthTcolor(rig.device[dev].color_T_depth().inverse()),
        depthTref(depthTcolor * colorTref),
        colorR(Kc.width, Kc.height, std::max<std::size_t>(s.positions.size(), 1024)),
        depthR(Kd.width, Kd.height, std::max<std::size_t>(s.positions.size(), 1024)),
        pts(s.positions.size()),
        nrm(s.positions.size()),
        blur(opt.sensor, static_cast<std::size_t>(Kc.width) * Kc.height * 3) {
    buildBackground();
    buildDepthTables();
  }

  Occluder& occluder(int mesh) noexcept { return occluders[mesh - 1]; }

  // Noise stream of this device's frame for one purpose (salt).
  std::uint64_t frameSeed(std::int64_t frame, std::uint64_t salt) const noexcept {
    return o.seed ^ (static_cast<std::uint64_t>(frame) << 20) ^
           (static_cast<std::uint64_t>(device) << 60) ^ salt;
  }

  // The wall as the color camera sees it when nothing is in front of it, with vignetting.
  void buildBackground() {
    const auto r = viewingRays(Kc, 8);
    const Se3 refTc = colorTref.inverse();
    const Eigen::Matrix3d R = refTc.rotationMatrix();
    const Vec3& c = refTc.translation();
    std::vector<float> base(r.size() * 3, 0.0f);
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (r[i].z() == 0) continue;  // outside the lens model: black, like the real corners
      const Vec3 d = R * r[i].cast<double>();
      if (d.z() <= 1e-9) continue;
      const double s = (o.wallMm - c.z()) / d.z();
      const Eigen::Vector3f col = wallAlbedo(c.x() + s * d.x(), c.y() + s * d.y());
      // Vignetting of the wide-angle lens: cos^4 falloff, mild.
      const float cosA = 1.0f / r[i].norm();
      const float v = 0.55f + 0.45f * cosA * cosA * cosA * cosA;
      for (int k = 0; k < 3; ++k) base[i * 3 + static_cast<std::size_t>(k)] = col[k] * v;
    }
    for (int variant = 0; variant < 4; ++variant)
      exposeStatic(base, o.sensor,
                   o.seed * 1315423911ull + static_cast<std::uint64_t>(device) * 97 +
                       static_cast<std::uint64_t>(variant),
                   background[variant]);
    rgb.resize(base.size());
  }

  // The depth camera's rays and the wall's depth along them.
  void buildDepthTables() {
    depthRay = viewingRays(Kd, 4);
    const Se3 refTd = depthTref.inverse();
    const Eigen::Matrix3d R = refTd.rotationMatrix();
    const Vec3& c = refTd.translation();
    wallDepth.assign(depthRay.size(), 0.0f);
    for (std::size_t i = 0; i < depthRay.size(); ++i) {
      if (depthRay[i].z() == 0) continue;
      const Vec3 d = R * depthRay[i].cast<double>();  // z of the ray in the depth frame is 1
      if (d.z() <= 1e-9) continue;
      wallDepth[i] = static_cast<float>((o.wallMm - c.z()) / d.z());
      depthRay[i].normalize();
    }
    clean.resize(depthRay.size());
    cosInc.resize(depthRay.size());
    skin.resize(depthRay.size());
    depth.resize(depthRay.size());
    ir.resize(depthRay.size());
  }

  // Skinned subject vertices and normals in a camera frame.
  void transformSubject(const Se3& cam_T_ref, const Se3& ref_T_head, const Se3& ref_T_torso) {
    const Affine A(cam_T_ref * ref_T_head), B(cam_T_ref * ref_T_torso);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const float w = subject.headWeight[i];
      const Eigen::Vector3f& p = subject.positions[i];
      const Eigen::Vector3f& n = subject.normals[i];
      if (w >= 1.0f) {
        pts[i] = A.R * p + A.t;
        nrm[i] = A.R * n;
      } else {
        pts[i] = (A.R * p + A.t) * w + (B.R * p + B.t) * (1 - w);
        nrm[i] = ((A.R * n) * w + (B.R * n) * (1 - w)).normalized();
      }
    }
  }

  // The occluders active at time tS, drawn into r.
  void drawOccluders(double tS, const Se3& cam_T_ref, Rasterizer& r, const core::Intrinsics& K) {
    for (const Occlusion& oc : o.occlusions) {
      Vec3 pos;
      if (!occluderPosition(oc, tS, o.distanceMm, pos)) continue;
      const int mesh = occluderMesh(oc.kind);
      Occluder& b = occluder(mesh);
      const Affine A(cam_T_ref * Se3(core::Quat::Identity(), pos));
      for (std::size_t i = 0; i < b.mesh.positions.size(); ++i) {
        b.pts[i] = A.R * b.mesh.positions[i] + A.t;
        b.nrm[i] = A.R * b.mesh.normals[i];
      }
      r.draw(b.pts, b.mesh.triangles, mesh, K);
    }
  }

  void renderColorOnce(double tS, const Se3& ref_T_head, const Se3& ref_T_torso) {
    transformSubject(colorTref, ref_T_head, ref_T_torso);
    colorR.clear();
    colorR.draw(pts, subject.triangles, kSubjectMesh, Kc);
    drawOccluders(tS, colorTref, colorR, Kc);
    const Occluder &hand = occluders[0], &oper = occluders[1];
    const MeshLook looks[3] = {{subject.triangles, nrm, subject.albedo, subject.photoUv,
                                subject.photoWeight, &subject.photo},
                               {hand.mesh.triangles, hand.nrm, hand.mesh.albedo, {}, {}, nullptr},
                               {oper.mesh.triangles, oper.nrm, oper.mesh.albedo, {}, {}, nullptr}};
    Lighting light;
    light.exposure = static_cast<float>(o.sensor.exposure);
    shade(colorR, looks, light, rgb.data());
  }

  void renderColor(double tS, std::int64_t frame, const PoseAt& poseAt) {
    std::memcpy(rgb.data(), background[frame & 3].data(), rgb.size());
    Se3 h, t;
    if (blur.on()) {
      blur.clear();
      for (int k = 0; k < MotionBlur::kSamples; ++k) {
        const double dt = blur.offsetS(k);
        poseAt(tS + dt, h, t);
        std::memcpy(rgb.data(), background[frame & 3].data(), rgb.size());
        renderColorOnce(tS + dt, h, t);
        blur.add(rgb.data());
      }
      blur.average(rgb.data());
    } else {
      poseAt(tS, h, t);
      renderColorOnce(tS, h, t);
    }
    addColorNoise(colorR, o.sensor, frameSeed(frame, 0xC0102ull), rgb.data());
  }

  // What each depth pixel sees before the sensor model: the surface's depth, its incidence angle
  // and whether it is skin (the subject and the hand).
  void gatherDepthScene() {
    const std::size_t n = depthRay.size();
    for (std::size_t i = 0; i < n; ++i) {
      const std::int32_t id = depthR.surface()[i];
      if (id == kNoSurface) {
        clean[i] = wallDepth[i];
        cosInc[i] = depthRay[i].z();  // the wall faces the rig: incidence = the ray's angle
        skin[i] = 0;
        continue;
      }
      const int m = surfaceMesh(id);
      const std::span<const Triangle> tris =
          m == kSubjectMesh ? std::span<const Triangle>(subject.triangles)
                            : std::span<const Triangle>(occluder(m).mesh.triangles);
      const std::span<const Eigen::Vector3f> normals =
          m == kSubjectMesh ? std::span<const Eigen::Vector3f>(nrm)
                            : std::span<const Eigen::Vector3f>(occluder(m).nrm);
      Eigen::Vector3f nn = interpolateAt(depthR, tris, normals, i);
      nn.normalize();
      clean[i] = depthR.depthMm()[i];
      cosInc[i] = std::abs(nn.dot(depthRay[i]));
      skin[i] = m <= 1 ? 1 : 0;
    }
  }

  void renderDepth(double tS, std::int64_t frame, const Se3& ref_T_head, const Se3& ref_T_torso) {
    transformSubject(depthTref, ref_T_head, ref_T_torso);
    depthR.clear();
    depthR.draw(pts, subject.triangles, kSubjectMesh, Kd);
    drawOccluders(tS, depthTref, depthR, Kd);
    gatherDepthScene();
    const DepthScene scene{Kd.width, Kd.height, clean, cosInc, skin, depthRay};
    senseDepth(scene, o.sensor, frameSeed(frame, 0xDE97ull), depth.data(), ir.data());
  }
};

DeviceRenderer::DeviceRenderer(const Rig& rig, int device, const SessionOptions& o,
                               const Subject& subject)
    : m_impl(new Impl(rig, device, o, subject)) {}
DeviceRenderer::~DeviceRenderer() {
  delete m_impl;
}

void DeviceRenderer::render(double tS, std::int64_t frame, const PoseAt& poseAt) {
  m_impl->renderColor(tS, frame, poseAt);
  core::Se3 h, t;
  poseAt(tS, h, t);
  m_impl->renderDepth(tS, frame, h, t);
}
void DeviceRenderer::moveTo(const core::Se3& ref_T_color) {
  Impl& d = *m_impl;
  d.colorTref = ref_T_color.inverse();
  d.depthTref = d.depthTcolor * d.colorTref;
  d.buildBackground();
  d.buildDepthTables();
}
const std::uint8_t* DeviceRenderer::colorRgb() const noexcept {
  return m_impl->rgb.data();
}
const std::uint16_t* DeviceRenderer::depthMm() const noexcept {
  return m_impl->depth.data();
}
const std::uint16_t* DeviceRenderer::ir() const noexcept {
  return m_impl->ir.data();
}
const core::Intrinsics& DeviceRenderer::colorIntrinsics() const noexcept {
  return m_impl->Kc;
}
const core::Intrinsics& DeviceRenderer::depthIntrinsics() const noexcept {
  return m_impl->Kd;
}
const Rasterizer& DeviceRenderer::colorRaster() const noexcept {
  return m_impl->colorR;
}
const Rasterizer& DeviceRenderer::depthRaster() const noexcept {
  return m_impl->depthR;
}
const core::Se3& DeviceRenderer::color_T_ref() const noexcept {
  return m_impl->colorTref;
}
const core::Se3& DeviceRenderer::depth_T_ref() const noexcept {
  return m_impl->depthTref;
}

}  // namespace nasion::sim
