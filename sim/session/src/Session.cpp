#include "nasion/sim/session/Session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "nasion/hal/camera/TriggerTrack.hpp"
#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/hal/camera/mkv/MkvWriter.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

namespace {

using core::makeError;
using core::Se3;
using core::Vec3;
constexpr double kDeg = std::numbers::pi / 180.0;

using core::splitMix64;

// The per-pixel noise streams.
using Rng = core::XorShift64Star;

// N(0, 1) samples by the inverse CDF at 65536 equally likely quantiles (exact to the table's
// resolution, identical everywhere), indexed by a random 16-bit number.
const std::vector<float>& gaussTable() {
  static const std::vector<float> t = [] {
    std::vector<float> v(65536);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double p = (static_cast<double>(i) + 0.5) / static_cast<double>(v.size());
      // Acklam's rational approximation of the normal quantile (|error| < 1.2e-9).
      static constexpr double kA[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                      -2.759285104469687e+02, 1.383577518672690e+02,
                                      -3.066479806614716e+01, 2.506628277459239e+00};
      static constexpr double kB[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                      -1.556989798598866e+02, 6.680131188771972e+01,
                                      -1.328068155288572e+01};
      static constexpr double kC[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                      -2.400758277161838e+00, -2.549732539343734e+00,
                                      4.374664141464968e+00,  2.938163982698783e+00};
      static constexpr double kD[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                      2.445134137142996e+00, 3.754408661907416e+00};
      double x;
      if (p < 0.02425) {
        const double q = std::sqrt(-2 * std::log(p));
        x = (((((kC[0] * q + kC[1]) * q + kC[2]) * q + kC[3]) * q + kC[4]) * q + kC[5]) /
            ((((kD[0] * q + kD[1]) * q + kD[2]) * q + kD[3]) * q + 1);
      } else if (p > 1 - 0.02425) {
        const double q = std::sqrt(-2 * std::log(1 - p));
        x = -(((((kC[0] * q + kC[1]) * q + kC[2]) * q + kC[3]) * q + kC[4]) * q + kC[5]) /
            ((((kD[0] * q + kD[1]) * q + kD[2]) * q + kD[3]) * q + 1);
      } else {
        const double q = p - 0.5, r = q * q;
        x = (((((kA[0] * r + kA[1]) * r + kA[2]) * r + kA[3]) * r + kA[4]) * r + kA[5]) * q /
            (((((kB[0] * r + kB[1]) * r + kB[2]) * r + kB[3]) * r + kB[4]) * r + 1);
      }
      v[i] = static_cast<float>(x);
    }
    return v;
  }();
  return t;
}

struct Affine {
  Eigen::Matrix3f R;
  Eigen::Vector3f t;
  explicit Affine(const Se3& T)
      : R(T.rotationMatrix().cast<float>()), t(T.translation().cast<float>()) {}
};

// An ellipsoid mesh (UV sphere), for the occluders.
struct Blob {
  std::vector<Eigen::Vector3f> positions, normals;
  std::vector<Triangle> triangles;
  std::vector<Eigen::Vector3f> albedo;
};
Blob makeBlob(const Eigen::Vector3f& semi, const Eigen::Vector3f& rgb) {
  Blob b;
  constexpr int kRings = 16, kSegs = 24;
  for (int r = 0; r <= kRings; ++r) {
    const double th = std::numbers::pi * r / kRings;
    for (int s = 0; s < kSegs; ++s) {
      const double ph = 2 * std::numbers::pi * s / kSegs;
      const Eigen::Vector3f u(static_cast<float>(std::sin(th) * std::cos(ph)),
                              static_cast<float>(std::cos(th)),
                              static_cast<float>(std::sin(th) * std::sin(ph)));
      b.positions.push_back(u.cwiseProduct(semi));
      b.normals.push_back(u.cwiseQuotient(semi).normalized());
      b.albedo.push_back(rgb);
    }
  }
  for (int r = 0; r < kRings; ++r) {
    for (int s = 0; s < kSegs; ++s) {
      const auto i = [&](int rr, int ss) {
        return static_cast<std::uint32_t>(rr * kSegs + (ss % kSegs));
      };
      b.triangles.push_back({i(r, s), i(r + 1, s), i(r + 1, s + 1)});
      b.triangles.push_back({i(r, s), i(r + 1, s + 1), i(r, s + 1)});
    }
  }
  return b;
}

// Wall albedo at a point of the wall plane (S_ref mm): painted plaster with a door frame and a
// skirting board, so the background has edges and texture like a clinic room.
Eigen::Vector3f wallColor(double X, double Y) {
  double shade = 1.0 + 0.06 * std::sin(X / 310.0 + 0.7) * std::cos(Y / 270.0) +
                 0.03 * std::sin(X / 57.0 + Y / 91.0);
  Eigen::Vector3f base(196, 190, 178);
  if (X > -760 && X < -660) base = {120, 96, 74};                          // door frame
  if (Y > 820) base = {150, 150, 150};                                     // skirting board / floor
  if (X > 1050 && X < 1500 && Y > -400 && Y < 100) base = {70, 110, 150};  // a poster
  return base * static_cast<float>(shade);
}

}  // namespace

core::Status validate(const SessionOptions& o) {
  const auto bad = [](const std::string& opt, const std::string& why) {
    return core::Status(makeError(opt + ": " + why));
  };
  if (o.outDir.empty()) return bad("--out", "required");
  if (o.subject < 0 || o.subject > 9999) return bad("--subject", "expected 0..9999");
  if (!(o.distanceMm >= 500 && o.distanceMm <= 900))
    return bad("--distance-mm", "expected 500..900 mm");
  if (!(o.durationS >= 0 && o.durationS <= 3600))
    return bad("--duration-s", "expected 0..3600 s (0: the preset's length)");
  if (!(o.wallMm >= o.distanceMm + 300 && o.wallMm <= 5000))
    return bad("--wall-mm", "expected distance + 300 .. 5000 mm");
  if (o.color != core::ColorResolution::R720p && o.color != core::ColorResolution::R1080p &&
      o.color != core::ColorResolution::R2160p)
    return bad("--color", "expected 720p, 1080p or 2160p");
  const SensorOptions& s = o.sensor;
  if (!(s.depthNoiseAMm >= 0 && s.depthNoiseAMm <= 50))
    return bad("--depth-noise-a-mm", "expected 0..50");
  if (!(s.depthNoiseBMm >= 0 && s.depthNoiseBMm <= 50))
    return bad("--depth-noise-b-mm", "expected 0..50");
  if (!(std::abs(s.depthSkinBiasMm) <= 50)) return bad("--depth-skin-bias-mm", "expected -50..50");
  if (!(s.depthMaxIncidenceDeg > 0 && s.depthMaxIncidenceDeg <= 90))
    return bad("--depth-max-incidence-deg", "expected (0, 90]");
  if (!(s.flyingJumpMm > 0)) return bad("--flying-jump-mm", "expected > 0");
  if (!(s.flyingProbability >= 0 && s.flyingProbability <= 1))
    return bad("--flying-probability", "expected 0..1");
  if (!(s.depthMinMm >= 0 && s.depthMinMm < s.depthMaxMm && s.depthMaxMm <= 65535))
    return bad("--depth-min-mm/--depth-max-mm", "expected 0 <= min < max <= 65535");
  if (!(s.colorReadNoise >= 0 && s.colorReadNoise <= 50))
    return bad("--color-read-noise", "expected 0..50 DN");
  if (!(s.colorShotNoise >= 0 && s.colorShotNoise <= 5))
    return bad("--color-shot-noise", "expected 0..5");
  if (!(s.exposure > 0 && s.exposure <= 4)) return bad("--exposure", "expected (0, 4]");
  if (s.jpegQuality < 1 || s.jpegQuality > 100) return bad("--jpeg-quality", "expected 1..100");
  if (!(s.motionBlurMs >= 0 && s.motionBlurMs <= 33))
    return bad("--motion-blur-ms", "expected 0..33 ms");
  for (const Occlusion& oc : o.occlusions) {
    if (!(oc.startS >= 0 && oc.durationS > 0))
      return bad("--occlusion", "expected START_S:DURATION_S with START >= 0, DURATION > 0");
  }
  for (const DropWindow& d : o.drops) {
    if (d.device < 0 || d.device > 1 || !(d.startS >= 0 && d.durationS > 0))
      return bad("--drop", "expected master|subordinate:START_S:DURATION_S");
  }
  if (!(o.randomDropProbability >= 0 && o.randomDropProbability < 1))
    return bad("--random-drops", "expected 0..1");
  for (double t : o.triggerTimesS) {
    if (!(t >= 0)) return bad("--triggers", "times must be >= 0 s");
  }
  if (!(o.referenceRateHz > 0 && o.referenceRateHz <= 1000))
    return bad("--reference-rate-hz", "expected (0, 1000]");
  if (!(o.referenceNoiseMm >= 0) || !(o.referenceNoiseDeg >= 0))
    return bad("--reference-noise", "expected >= 0");
  if (!(o.referenceDropProbability >= 0 && o.referenceDropProbability < 1))
    return bad("--reference-drops", "expected 0..1");
  return core::Ok{};
}

// ---- one device's renderer ---------------------------------------------------------------

struct DeviceRenderer::Impl {
  const SessionOptions& o;
  const Subject& head;
  int device;
  core::Intrinsics Kc, Kd;
  Se3 colorTref, depthTref;
  Rasterizer colorR, depthR;
  std::vector<Eigen::Vector3f> pts, nrm;  // head, per render
  Blob hand, oper;
  std::vector<Eigen::Vector3f> handPts, handNrm, operPts, operNrm;  // occluders, per render
  std::vector<std::uint8_t> background[4];
  std::vector<std::uint8_t> rgb;
  std::vector<float> accum;
  std::vector<Eigen::Vector3f> depthRay;  // unit ray per depth pixel (zero: outside the lens model)
  std::vector<float> wallDepth;           // mm, 0 invalid
  std::vector<float> clean;               // depth before noise
  std::vector<float> cosInc;
  std::vector<std::uint8_t> skin;
  std::vector<std::uint16_t> depth, ir;

  Impl(const Rig& rig, int dev, const SessionOptions& opt, const Subject& h)
      : o(opt),
        head(h),
        device(dev),
        Kc(core::colorModeIntrinsics(rig.device[dev].color, opt.color).value()),
        Kd(core::depthModeIntrinsics(rig.device[dev].depth, core::DepthMode::NfovUnbinned).value()),
        colorTref(dev == 0 ? Se3() : rig.calibration.ref_T_sub.inverse()),
        depthTref(rig.device[dev].color_T_depth().inverse() * colorTref),
        colorR(Kc.width, Kc.height, std::max<std::size_t>(h.positions.size(), 1024)),
        depthR(Kd.width, Kd.height, std::max<std::size_t>(h.positions.size(), 1024)),
        pts(h.positions.size()),
        nrm(h.positions.size()),
        hand(makeBlob({42, 95, 22}, {205, 150, 125})),
        oper(makeBlob({190, 480, 130}, {55, 70, 95})) {
    buildBackground();
    buildDepthTables();
  }

  // Unit viewing rays of every pixel of K, from an exact unprojection every `step` pixels and
  // bilinear interpolation between (rays vary smoothly; the error is far below 1e-4 rad).
  static std::vector<Eigen::Vector3f> rays(const core::Intrinsics& K, int step) {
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

  void buildBackground() {
    const auto r = rays(Kc, 8);
    const Se3 refTc = colorTref.inverse();
    const Eigen::Matrix3d R = refTc.rotationMatrix();
    const Vec3& c = refTc.translation();
    std::vector<float> base(r.size() * 3, 0.0f);
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (r[i].z() == 0) continue;  // outside the lens model: black, like the real corners
      const Vec3 d = R * r[i].cast<double>();
      if (d.z() <= 1e-9) continue;
      const double s = (o.wallMm - c.z()) / d.z();
      const Eigen::Vector3f col = wallColor(c.x() + s * d.x(), c.y() + s * d.y());
      // Vignetting of the wide-angle lens: cos^4 falloff, mild.
      const float cosA = 1.0f / r[i].norm();
      const float v = 0.55f + 0.45f * cosA * cosA * cosA * cosA;
      for (int k = 0; k < 3; ++k) base[i * 3 + static_cast<std::size_t>(k)] = col[k] * v;
    }
    const auto& g = gaussTable();
    for (int variant = 0; variant < 4; ++variant) {
      Rng rng(o.seed * 1315423911ull + static_cast<std::uint64_t>(device) * 97 +
              static_cast<std::uint64_t>(variant));
      auto& bg = background[variant];
      bg.resize(base.size());
      for (std::size_t i = 0; i < base.size(); ++i) {
        const float I = base[i] * static_cast<float>(o.sensor.exposure);
        const float sigma = std::sqrt(static_cast<float>(
            o.sensor.colorReadNoise * o.sensor.colorReadNoise + o.sensor.colorShotNoise * I));
        const float v = I + sigma * g[rng.next() >> 48];
        bg[i] = static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
      }
    }
    rgb.resize(base.size());
    if (o.sensor.motionBlurMs > 0) accum.resize(base.size());
  }

  void buildDepthTables() {
    depthRay = rays(Kd, 4);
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

  // Skinned head vertices and normals in a camera frame.
  void transformHead(const Se3& cam_T_ref, const Se3& ref_T_head, const Se3& ref_T_torso) {
    const Affine A(cam_T_ref * ref_T_head), B(cam_T_ref * ref_T_torso);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const float w = head.headWeight[i];
      const Eigen::Vector3f& p = head.positions[i];
      const Eigen::Vector3f& n = head.normals[i];
      if (w >= 1.0f) {
        pts[i] = A.R * p + A.t;
        nrm[i] = A.R * n;
      } else {
        pts[i] = (A.R * p + A.t) * w + (B.R * p + B.t) * (1 - w);
        nrm[i] = ((A.R * n) * w + (B.R * n) * (1 - w)).normalized();
      }
    }
  }

  // Occluders active at time tS, drawn into r as meshes 1 (hand) and 2 (operator).
  void drawOccluders(double tS, const Se3& cam_T_ref, Rasterizer& r, const core::Intrinsics& K) {
    for (const Occlusion& oc : o.occlusions) {
      if (tS < oc.startS || tS >= oc.startS + oc.durationS) continue;
      const double f = (tS - oc.startS) / oc.durationS;
      const bool isHand = oc.kind == Occlusion::Kind::Hand;
      const Blob& b = isHand ? hand : oper;
      // The hand sweeps across in front of the face; the operator walks across close to the rig.
      const Vec3 pos = isHand ? Vec3(177.5 - 260.0 + 520.0 * f, 10.0, o.distanceMm - 130.0)
                              : Vec3(-700.0 + 1755.0 * f, 100.0, 420.0);
      const Affine A(cam_T_ref * Se3(core::Quat::Identity(), pos));
      auto& P = isHand ? handPts : operPts;
      auto& N = isHand ? handNrm : operNrm;
      P.resize(b.positions.size());
      N.resize(b.positions.size());
      for (std::size_t i = 0; i < b.positions.size(); ++i) {
        P[i] = A.R * b.positions[i] + A.t;
        N[i] = A.R * b.normals[i];
      }
      r.draw(P, b.triangles, isHand ? 1 : 2, K);
    }
  }

  void renderColorOnce(double tS, const Se3& ref_T_head, const Se3& ref_T_torso) {
    transformHead(colorTref, ref_T_head, ref_T_torso);
    colorR.clear();
    colorR.draw(pts, head.triangles, 0, Kc);
    drawOccluders(tS, colorTref, colorR, Kc);
    const MeshLook looks[3] = {
        {head.triangles, nrm, head.albedo, head.photoUv, head.photoWeight, &head.photo},
        {hand.triangles, handNrm, hand.albedo, {}, {}, nullptr},
        {oper.triangles, operNrm, oper.albedo, {}, {}, nullptr}};
    Lighting light;
    light.exposure = static_cast<float>(o.sensor.exposure);
    shade(colorR, looks, light, rgb.data());
  }

  void renderColor(double tS, std::int64_t frame, const PoseAt& poseAt) {
    std::memcpy(rgb.data(), background[frame & 3].data(), rgb.size());
    Se3 h, t;
    if (o.sensor.motionBlurMs > 0) {
      // Three samples over the exposure, centred on the frame time, averaged.
      constexpr int kSamples = 3;
      std::fill(accum.begin(), accum.end(), 0.0f);
      for (int k = 0; k < kSamples; ++k) {
        const double dt =
            (static_cast<double>(k) / (kSamples - 1) - 0.5) * o.sensor.motionBlurMs * 1e-3;
        poseAt(tS + dt, h, t);
        std::memcpy(rgb.data(), background[frame & 3].data(), rgb.size());
        renderColorOnce(tS + dt, h, t);
        for (std::size_t i = 0; i < rgb.size(); ++i) accum[i] += static_cast<float>(rgb[i]);
      }
      for (std::size_t i = 0; i < rgb.size(); ++i)
        rgb[i] = static_cast<std::uint8_t>(std::clamp(accum[i] / kSamples + 0.5f, 0.0f, 255.0f));
    } else {
      poseAt(tS, h, t);
      renderColorOnce(tS, h, t);
    }
    addColorNoise(frame);
  }

  void addColorNoise(std::int64_t frame) {
    const PixelRect& d = colorR.dirty();
    if (d.empty()) return;
    const auto& g = gaussTable();
    Rng rng(o.seed ^ (static_cast<std::uint64_t>(frame) << 20) ^
            (static_cast<std::uint64_t>(device) << 60) ^ 0xC0102ull);
    const float read2 = static_cast<float>(o.sensor.colorReadNoise * o.sensor.colorReadNoise);
    const float shot = static_cast<float>(o.sensor.colorShotNoise);
    for (int y = d.y0; y < d.y1; ++y) {
      for (int x = d.x0; x < d.x1; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * colorR.width() + x;
        if (colorR.surface()[i] == kNoSurface) continue;
        std::uint8_t* p = rgb.data() + i * 3;
        const std::uint64_t r = rng.next();
        for (int k = 0; k < 3; ++k) {
          const float I = p[k];
          const float v = I + std::sqrt(read2 + shot * I) * g[(r >> (16 * k)) & 0xFFFF];
          p[k] = static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
        }
      }
    }
  }

  void renderDepth(double tS, std::int64_t frame, const Se3& ref_T_head, const Se3& ref_T_torso) {
    transformHead(depthTref, ref_T_head, ref_T_torso);
    depthR.clear();
    depthR.draw(pts, head.triangles, 0, Kd);
    drawOccluders(tS, depthTref, depthR, Kd);
    const SensorOptions& s = o.sensor;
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
          m == 0 ? std::span<const Triangle>(head.triangles)
                 : std::span<const Triangle>(m == 1 ? hand.triangles : oper.triangles);
      const std::span<const Eigen::Vector3f> normals =
          m == 0 ? std::span<const Eigen::Vector3f>(nrm)
                 : std::span<const Eigen::Vector3f>(m == 1 ? handNrm : operNrm);
      Eigen::Vector3f nn = interpolateAt(depthR, tris, normals, i);
      nn.normalize();
      clean[i] = depthR.depthMm()[i];
      cosInc[i] = std::abs(nn.dot(depthRay[i]));
      skin[i] = m <= 1 ? 1 : 0;
    }
    const auto& g = gaussTable();
    Rng rng(o.seed ^ (static_cast<std::uint64_t>(frame) << 20) ^
            (static_cast<std::uint64_t>(device) << 60) ^ 0xDE97ull);
    const float cosMax = static_cast<float>(std::cos(s.depthMaxIncidenceDeg * kDeg));
    const int w = Kd.width, h = Kd.height;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        float z = clean[i];
        const std::uint64_t r = rng.next();
        if (z <= 0 || depthRay[i].z() == 0 || cosInc[i] < cosMax) {
          depth[i] = 0;
          ir[i] = static_cast<std::uint16_t>(20 + (r & 15));
          continue;
        }
        // Flying pixels: a ToF pixel straddling a depth edge mixes the two surfaces' returns.
        float zn = z, zf = z;
        if (x > 0 && x < w - 1 && y > 0 && y < h - 1) {
          for (const std::size_t j :
               {i - 1, i + 1, i - static_cast<std::size_t>(w), i + static_cast<std::size_t>(w)}) {
            const float v = clean[j] > 0 ? clean[j] : z;
            zn = std::min(zn, v);
            zf = std::max(zf, v);
          }
        }
        const double u = static_cast<double>(r >> 40) * 0x1.0p-24;
        if (zf - zn > static_cast<float>(s.flyingJumpMm) && u < s.flyingProbability)
          z = zn + static_cast<float>(static_cast<double>((r >> 8) & 0xFFFF) / 65535.0) * (zf - zn);
        else if (skin[i])
          z += static_cast<float>(s.depthSkinBiasMm);
        const float zm = z * 1e-3f;
        const float sigma = static_cast<float>(s.depthNoiseAMm + s.depthNoiseBMm * zm * zm);
        z += sigma * g[r & 0xFFFF];
        const float q = std::round(z);
        depth[i] = (q < static_cast<float>(s.depthMinMm) || q > static_cast<float>(s.depthMaxMm))
                       ? 0
                       : static_cast<std::uint16_t>(q);
        // Active IR amplitude: albedo x cos(incidence) / range^2, with 3 % noise.
        const float rho = skin[i] ? 0.55f : 0.65f;
        const float a = 2200.0f * rho * cosInc[i] / std::max(0.05f, zm * zm);
        ir[i] = static_cast<std::uint16_t>(
            std::clamp(a * (1.0f + 0.03f * g[(r >> 16) & 0xFFFF]), 0.0f, 65535.0f));
      }
    }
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
  Se3 h, t;
  poseAt(tS, h, t);
  m_impl->renderDepth(tS, frame, h, t);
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
const Se3& DeviceRenderer::color_T_ref() const noexcept {
  return m_impl->colorTref;
}
const Se3& DeviceRenderer::depth_T_ref() const noexcept {
  return m_impl->depthTref;
}

// ---- the session -------------------------------------------------------------------------

namespace {

std::string sessionJson(const SessionOptions& o, const Rig& rig, std::int64_t frames) {
  std::ostringstream s;
  s.precision(10);
  s << "{\n  \"generator\": \"nasion synth\",\n  \"format\": 1,\n"
    << "  \"preset\": \"" << toString(o.preset) << "\",\n  \"subject\": " << o.subject
    << ",\n  \"seed\": " << o.seed << ",\n  \"color\": \"" << core::toString(o.color)
    << "\",\n  \"depth\": \"NFOV_UNBINNED\",\n  \"fps\": 30,\n  \"frames\": " << frames
    << ",\n  \"distance_mm\": " << o.distanceMm << ",\n  \"wall_mm\": " << o.wallMm
    << ",\n  \"subordinate_delay_us\": " << kSubordinateDelayUs << ",\n  \"serials\": [\""
    << rig.serial[0] << "\", \"" << rig.serial[1] << "\"],\n"
    << "  \"sensor\": {\"depth_noise_a_mm\": " << o.sensor.depthNoiseAMm
    << ", \"depth_noise_b_mm\": " << o.sensor.depthNoiseBMm
    << ", \"depth_skin_bias_mm\": " << o.sensor.depthSkinBiasMm
    << ", \"depth_max_incidence_deg\": " << o.sensor.depthMaxIncidenceDeg
    << ", \"flying_jump_mm\": " << o.sensor.flyingJumpMm
    << ", \"flying_probability\": " << o.sensor.flyingProbability
    << ", \"depth_min_mm\": " << o.sensor.depthMinMm
    << ", \"depth_max_mm\": " << o.sensor.depthMaxMm
    << ", \"color_read_noise\": " << o.sensor.colorReadNoise
    << ", \"color_shot_noise\": " << o.sensor.colorShotNoise
    << ", \"exposure\": " << o.sensor.exposure << ", \"jpeg_quality\": " << o.sensor.jpegQuality
    << ", \"motion_blur_ms\": " << o.sensor.motionBlurMs << "},\n  \"occlusions\": [";
  for (std::size_t i = 0; i < o.occlusions.size(); ++i) {
    const auto& oc = o.occlusions[i];
    s << (i ? ", " : "") << "{\"start_s\": " << oc.startS << ", \"duration_s\": " << oc.durationS
      << ", \"kind\": \"" << (oc.kind == Occlusion::Kind::Hand ? "hand" : "operator") << "\"}";
  }
  s << "],\n  \"drops\": [";
  for (std::size_t i = 0; i < o.drops.size(); ++i) {
    const auto& d = o.drops[i];
    s << (i ? ", " : "") << "{\"device\": \"" << (d.device == 0 ? "master" : "subordinate")
      << "\", \"start_s\": " << d.startS << ", \"duration_s\": " << d.durationS << "}";
  }
  s << "],\n  \"random_drop_probability\": " << o.randomDropProbability << ",\n  \"triggers_s\": [";
  for (std::size_t i = 0; i < o.triggerTimesS.size(); ++i)
    s << (i ? ", " : "") << o.triggerTimesS[i];
  s << "],\n  \"reference\": " << (o.reference ? "true" : "false") << "\n}\n";
  return s.str();
}

core::Status writeText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) return makeError(path + ": cannot write");
  return core::Ok{};
}

bool dropped(const SessionOptions& o, int device, double tS, std::int64_t frame) {
  for (const DropWindow& d : o.drops) {
    if (d.device == device && tS >= d.startS && tS < d.startS + d.durationS) return true;
  }
  if (device == 1 && o.randomDropProbability > 0) {
    Rng r(o.seed ^ 0xD509ull ^ (static_cast<std::uint64_t>(frame) << 24));
    return r.uniform() < o.randomDropProbability;
  }
  return false;
}

}  // namespace

core::Status writeSession(const SessionOptions& o, const Subject& head,
                          const std::function<void(const Progress&)>& progress) {
  if (auto v = validate(o); !v.ok()) return v;
  if (head.positions.empty() || head.headWeight.size() != head.positions.size() ||
      head.normals.size() != head.positions.size() || head.albedo.size() != head.positions.size() ||
      head.photoUv.size() != head.positions.size() ||
      head.photoWeight.size() != head.positions.size())
    return makeError("synthetic head: per-vertex attributes do not match the vertices");
  auto rigE = makeRig();
  if (!rigE.ok()) return rigE.error();
  const Rig& rig = rigE.value();
  std::error_code ec;
  std::filesystem::create_directories(o.outDir, ec);
  if (ec) return makeError(o.outDir + ": cannot create the directory: " + ec.message());

  const Trajectory traj = Trajectory::make(o.preset, o.seed);
  const double duration = o.durationS > 0 ? o.durationS : traj.naturalDurationS();
  const std::int64_t frames = static_cast<std::int64_t>(std::floor(duration * 30.0 + 1e-9));
  const Se3 neutral = neutralPose(o.distanceMm);
  const auto poseAt = [&](double t, Se3& h, Se3& torso) {
    const HeadMotion m = traj.at(t);
    h = applyMotion(neutral, m);
    torso = Se3(core::Quat::Identity(), m.translationMm) * neutral;
  };

  std::unique_ptr<hal::mkv::MkvWriter> writer[2];
  for (int d = 0; d < 2; ++d) {
    hal::mkv::RecordingSpec spec;
    spec.config.colorResolution = o.color;
    spec.config.syncMode = d == 0 ? hal::WiredSyncMode::Master : hal::WiredSyncMode::Subordinate;
    spec.config.subordinateDelayOffMasterUs = d == 0 ? 0 : kSubordinateDelayUs;
    spec.device = {rig.serial[d], "1.6.110", "1.6.79"};
    spec.calibrationJson = rig.calibrationJson[d];
    if (d == 0) spec.customTracks.push_back({hal::kTriggerTrackName, hal::kTriggerCodecId, {}});
    spec.dateUtc = 1767225600;  // 2026-01-01T00:00:00Z: a fixed date keeps the files reproducible
    spec.uidSeed = splitMix64(o.seed * 31 + static_cast<std::uint64_t>(o.subject) * 7 +
                              static_cast<std::uint64_t>(d) + 1);
    auto w =
        hal::mkv::MkvWriter::create(o.outDir + (d == 0 ? "/master.mkv" : "/subordinate.mkv"), spec);
    if (!w.ok()) return w.error();
    writer[d] = std::move(w.value());
  }

  DeviceRenderer master(rig, 0, o, head), sub(rig, 1, o, head);
  DeviceRenderer* dev[2] = {&master, &sub};
  std::string truth = std::string(core::kPoseCsvHeader) + ",segment\n";
  std::vector<double> triggers = o.triggerTimesS;
  std::sort(triggers.begin(), triggers.end());
  std::size_t nextTrigger = 0;
  char row[256];
  for (std::int64_t k = 0; k < frames; ++k) {
    const std::int64_t tm = frameTimestampUs(k);
    const double tS = static_cast<double>(tm - kFirstTimestampUs) * 1e-6;
    // Trigger edges up to this frame, on the master's clock.
    while (nextTrigger < triggers.size() && triggers[nextTrigger] <= tS) {
      const auto block = hal::encodeTrigger({static_cast<std::uint32_t>(nextTrigger), 1, 0});
      const std::int64_t tp =
          kFirstTimestampUs + static_cast<std::int64_t>(std::llround(triggers[nextTrigger] * 1e6));
      if (auto s = writer[0]->writeCustom(0, tp, block); !s.ok()) return s;
      ++nextTrigger;
    }
    for (int d = 0; d < 2; ++d) {
      const std::int64_t td = tm + (d == 0 ? 0 : kSubordinateDelayUs);
      const double t = static_cast<double>(td - kFirstTimestampUs) * 1e-6;
      if (dropped(o, d, t, k)) continue;
      DeviceRenderer& r = *dev[d];
      r.render(t, k, poseAt);
      const core::Intrinsics& Kc = r.colorIntrinsics();
      const auto jpeg = hal::jpeg::encode(r.colorRgb(), Kc.width, Kc.height, Kc.width * 3,
                                          hal::jpeg::PixelFormat::Rgb24, o.sensor.jpegQuality, 1);
      hal::Capture c;
      c.color = {jpeg.data(), jpeg.size(), Kc.width, Kc.height, 0, td};
      const std::size_t dn =
          static_cast<std::size_t>(r.depthIntrinsics().width) * r.depthIntrinsics().height;
      c.depth = {reinterpret_cast<const std::uint8_t*>(r.depthMm()),
                 dn * 2,
                 r.depthIntrinsics().width,
                 r.depthIntrinsics().height,
                 r.depthIntrinsics().width * 2,
                 td};
      c.ir = {reinterpret_cast<const std::uint8_t*>(r.ir()),
              dn * 2,
              r.depthIntrinsics().width,
              r.depthIntrinsics().height,
              r.depthIntrinsics().width * 2,
              td};
      c.deviceTimestampUs = td;
      c.sequence = static_cast<std::uint64_t>(k);
      if (auto s = writer[d]->writeCapture(c); !s.ok()) return s;
    }
    Se3 h, torso;
    poseAt(tS, h, torso);
    core::PoseRow pr;
    pr.tUs = tm;
    pr.seq = static_cast<std::uint64_t>(k);
    pr.valid = true;
    std::snprintf(pr.status, sizeof pr.status, "TRUTH");
    pr.ref_T_head = h;
    const std::size_t len = core::formatPoseRow(pr, row, sizeof row);
    truth.append(row, len);
    truth += ',';
    truth += traj.segmentAt(tS);
    truth += '\n';
    if (progress) progress({k + 1, frames});
  }
  for (int d = 0; d < 2; ++d) {
    if (auto s = writer[d]->close(); !s.ok()) return s;
  }
  if (auto s = writeText(o.outDir + "/truth.csv", truth); !s.ok()) return s;
  if (auto s = core::saveRig(rig.calibration, o.outDir + "/rig.json"); !s.ok()) return s;
  if (auto s = writeText(o.outDir + "/session.json", sessionJson(o, rig, frames)); !s.ok())
    return s;

  if (o.reference) {
    // An NDI-like optical tracker: its own frame (the camera bar 1.4 m away, to the side and
    // above), a marker on the forehead, its own clock and rate, noise, and lost frames.
    const Se3 ndi_T_ref = Se3(core::Quat(Eigen::AngleAxisd(35 * kDeg, Vec3::UnitY()) *
                                         Eigen::AngleAxisd(-20 * kDeg, Vec3::UnitX())),
                              Vec3(-600.0, 350.0, 1400.0));
    const Se3 head_T_marker(core::Quat(Eigen::AngleAxisd(10 * kDeg, Vec3::UnitX())),
                            Vec3(0.0, 5.0, 60.0));
    Rng rng(o.seed ^ 0x4E4449ull);
    const auto& g = gaussTable();
    std::string ref = std::string(core::kPoseCsvHeader) + "\n";
    const auto samples =
        static_cast<std::uint64_t>(std::floor(duration * o.referenceRateHz + 1e-9));
    for (std::uint64_t seq = 0; seq < samples; ++seq) {
      const double t = static_cast<double>(seq) / o.referenceRateHz;
      Se3 h, torso;
      poseAt(t, h, torso);
      core::PoseRow pr;
      pr.tUs = static_cast<std::int64_t>(std::llround((t + o.referenceClockOffsetMs * 1e-3) * 1e6));
      pr.seq = seq;
      const bool lost = rng.uniform() < o.referenceDropProbability;
      pr.valid = !lost;
      std::snprintf(pr.status, sizeof pr.status, lost ? "MISSING" : "REFERENCE");
      core::Vec6 noise;
      for (int i = 0; i < 6; ++i) noise[i] = g[rng.next() >> 48];
      noise.head<3>() *= o.referenceNoiseMm;
      noise.tail<3>() *= o.referenceNoiseDeg * kDeg;
      pr.ref_T_head = lost ? Se3() : Se3::exp(noise) * (ndi_T_ref * h * head_T_marker);
      const std::size_t len = core::formatPoseRow(pr, row, sizeof row);
      ref.append(row, len);
      ref += '\n';
    }
    if (auto s = writeText(o.outDir + "/reference.csv", ref); !s.ok()) return s;
  }
  return phm::savePhm(head.model, o.outDir + "/subject.phm");
}

}  // namespace nasion::sim
