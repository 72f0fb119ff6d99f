#include "nasion/firmware/session/Enroll.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "nasion/firmware/session/Session.hpp"
#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/tracking/core/CameraModel.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"
#include "nasion/tracking/stereo/Triangulation.hpp"

namespace nasion::firmware {

namespace {

using core::Vec2;
using core::Vec3;
using Points = std::array<landmarks::Point, 68>;

// The box the shape predictor fits in, from landmarks of the face (the detector's box relative
// to the landmarks' bounding box without the jaw: tracking/track FaceRegions' defaults).
landmarks::Box boxAround(const Points& p) {
  float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
  for (std::size_t i = 17; i < 68; ++i) {
    x0 = std::min(x0, p[i].x);
    y0 = std::min(y0, p[i].y);
    x1 = std::max(x1, p[i].x);
    y1 = std::max(y1, p[i].y);
  }
  const float size = std::max(x1 - x0, y1 - y0), bs = 1.33f * size;
  return {0.5f * (x0 + x1) - 0.05f * size - 0.5f * bs, 0.5f * (y0 + y1) + 0.09f * size - 0.5f * bs,
          bs, bs};
}

// Measures synchronous pairs: landmarks, their triangulation, the depth points around the face.
class Measurer {
 public:
  Measurer(const core::View color[2], const core::View depth[2], landmarks::Detector& det)
      : m_det(det) {
    for (int c = 0; c < 2; ++c) {
      m_color[c] = color[c];
      m_depth[c] = depth[c];
      const auto& K = depth[c].K;
      m_rays[c].assign(static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height),
                       Vec3::Zero());
      for (int v = 0; v < K.height; ++v) {
        for (int u = 0; u < K.width; ++u) {
          Vec2 xy;
          if (core::unprojectNormalized(K, Vec2(u, v), xy))
            m_rays[c][static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) +
                      static_cast<std::size_t>(u)] = Vec3(xy.x(), xy.y(), 1.0);
        }
      }
      m_full[c].resize(static_cast<std::size_t>(color[c].K.width) *
                       static_cast<std::size_t>(color[c].K.height));
    }
  }

  enroll::DepthCameras cameras() const {
    enroll::DepthCameras d;
    for (int c = 0; c < 2; ++c) {
      const core::Se3 ref_T_cam = m_depth[c].cam_T_ref.inverse();
      d.centre[c] = ref_T_cam.translation();
      d.axis[c] = ref_T_cam.rotation() * Vec3::UnitZ();
    }
    return d;
  }

  // False when a capture lacks colour or depth (one camera missing).
  bool measure(const hal::Capture* cap[2], enroll::EnrollFrame& f) {
    f.tUs = cap[0]->deviceTimestampUs;
    bool have[2] = {false, false};
    for (int c = 0; c < 2; ++c) {
      if (!cap[c]->color.present() || !cap[c]->depth.present()) return false;
      have[c] = landmarksIn(c, *cap[c]);
    }
    f.haveLandmarks = have[0] && have[1] && triangulate(f);
    for (int c = 0; c < 2; ++c)
      if (!f.haveLandmarks) m_have[c] = false;  // detect again next time
    if (f.haveLandmarks) {
      m_centre = f.landmarks[27];
      m_haveCentre = true;
    }
    if (!m_haveCentre) return true;
    for (int c = 0; c < 2; ++c) depthPoints(c, cap[c]->depth.u16(), f);
    return true;
  }

 private:
  bool landmarksIn(int c, const hal::Capture& k) {
    const auto& K = m_color[c].K;
    const std::span<const std::uint8_t> jpeg(k.color.data, k.color.size);
    const auto r = m_dec.decode(jpeg, hal::jpeg::PixelFormat::Gray8, m_full[c].data(),
                                m_full[c].size(), K.width);
    if (r.status != hal::jpeg::DecodeStatus::Ok) return m_have[c] = false;
    const landmarks::GrayView full{m_full[c].data(), r.width, r.height, K.width};
    if (!m_have[c]) {
      // Acquire at half resolution (as the tracker), then fit at full resolution.
      const int w = (K.width + 1) / 2;
      m_half.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>((K.height + 1) / 2));
      const auto h = m_dec.decodeScaled(jpeg, 2, hal::jpeg::PixelFormat::Gray8, m_half.data(),
                                        m_half.size(), w);
      if (h.status != hal::jpeg::DecodeStatus::Ok) return false;
      const auto faces = m_det.detect({m_half.data(), h.width, h.height, w}, 0, 0.3, 40.0f);
      if (faces.empty()) return false;
      for (std::size_t i = 0; i < 68; ++i)
        m_points[c][i] = {2.0f * faces[0].points[i].x, 2.0f * faces[0].points[i].y};
    }
    landmarks::Face probe;
    probe.points = m_points[c];
    const landmarks::Face f =
        m_det.fit(full, boxAround(m_points[c]), landmarks::eyeLineRollDeg(probe));
    m_points[c] = f.points;
    return m_have[c] = true;
  }

  bool triangulate(enroll::EnrollFrame& f) const {
    double ss = 0;
    int n = 0;
    for (std::size_t i = 0; i < 68; ++i) {
      const Vec2 a(m_points[0][i].x, m_points[0][i].y), b(m_points[1][i].x, m_points[1][i].y);
      if (!stereo::triangulate(m_color[0], a, m_color[1], b, 1.5, f.landmarks[i])) return false;
      if (i < 17) continue;  // the jaw line is a contour: not the same point in both views
      for (int c = 0; c < 2; ++c) {
        Vec2 uv;
        if (!core::project(m_color[c].K, m_color[c].cam_T_ref * f.landmarks[i], uv)) return false;
        ss += (uv - (c == 0 ? a : b)).squaredNorm();
        ++n;
      }
    }
    f.landmarkReprojPx = std::sqrt(ss / n);
    const double eyes = (f.landmarks[36] - f.landmarks[45]).norm();
    const double pxScale = m_color[0].K.width / 1920.0;
    return f.landmarkReprojPx < 2.5 * pxScale && eyes > 60.0 && eyes < 130.0;
  }

  void depthPoints(int c, const std::uint16_t* depth, enroll::EnrollFrame& f) const {
    const auto& K = m_depth[c].K;
    const core::Se3 ref_T_cam = m_depth[c].cam_T_ref.inverse();
    const core::Mat3 R = ref_T_cam.rotationMatrix();
    const Vec3& t = ref_T_cam.translation();
    const Vec3 centreCam = m_depth[c].cam_T_ref * m_centre;
    constexpr double kRadiusMm = 150.0;
    for (int v = 0; v < K.height; v += 2) {
      for (int u = 0; u < K.width; u += 2) {
        const std::size_t k = static_cast<std::size_t>(v) * static_cast<std::size_t>(K.width) +
                              static_cast<std::size_t>(u);
        const std::uint16_t z = depth[k];
        if (z == 0 || std::abs(z - centreCam.z()) > kRadiusMm) continue;
        const Vec3 p = m_rays[c][k] * z;
        if (m_rays[c][k].z() == 0 || (p - centreCam).squaredNorm() > kRadiusMm * kRadiusMm)
          continue;
        f.points[c].push_back((R * p + t).cast<float>());
      }
    }
    if (!f.haveLandmarks) return;
    // The skin bias: the measured depth at the nose landmarks against their triangulated depth.
    for (std::size_t i = 27; i <= 35; ++i) {
      const Vec3 pc = m_depth[c].cam_T_ref * f.landmarks[i];
      Vec2 uv;
      if (!core::project(K, pc, uv)) continue;
      const int u = static_cast<int>(std::lround(uv.x())),
                v = static_cast<int>(std::lround(uv.y()));
      if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
      const std::uint16_t z = depth[static_cast<std::size_t>(v * K.width + u)];
      if (z == 0) continue;
      const double s = z - pc.z();
      if (std::abs(s) < 15.0) f.biasSamples.push_back(static_cast<float>(s));
    }
  }

  landmarks::Detector& m_det;
  core::View m_color[2], m_depth[2];
  std::vector<Vec3> m_rays[2];
  std::vector<std::uint8_t> m_full[2], m_half;
  hal::jpeg::Decoder m_dec;
  Points m_points[2]{};
  bool m_have[2] = {false, false};
  Vec3 m_centre = Vec3::Zero();
  bool m_haveCentre = false;
};

}  // namespace

core::Expected<EnrollSessionResult> enrollSession(const std::string& dir,
                                                  const EnrollSessionOptions& o) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  SessionOptions so;
  so.rigPath = o.rigPath;
  so.phm = Load::Skip;  // never the true model, nor the truth
  so.truth = Load::Skip;
  auto opened = Session::open(dir, so);
  if (!opened.ok()) return opened.error();
  Session& s = *opened;
  auto prior = enroll::loadMakeHuman(o.priorDir);
  if (!prior.ok()) return prior.error();
  core::View color[2], depth[2];
  const core::Se3 colorTref[2] = {core::Se3(), s.rig.ref_T_sub.inverse()};
  const std::string src[2] = {s.paths.master, s.paths.subordinate};
  for (int d = 0; d < 2; ++d) {
    const auto& cfg = s.recording[d]->info().config;
    auto Kc = core::colorModeIntrinsics(s.calibration[d].color, cfg.colorResolution);
    if (!Kc.ok()) return core::makeError(src[d] + ": calibration: " + Kc.error().message);
    auto Kd = core::depthModeIntrinsics(s.calibration[d].depth, cfg.depthMode);
    if (!Kd.ok()) return core::makeError(src[d] + ": calibration: " + Kd.error().message);
    color[d] = {*Kc, colorTref[d]};
    depth[d] = {*Kd, s.calibration[d].color_T_depth().inverse() * colorTref[d]};
  }
  auto det =
      landmarks::Detector::create(landmarks::kDefaultModel, landmarks::defaultBlazeFaceModel());
  if (!det.ok()) return det.error();
  Measurer meas(color, depth, **det);

  EnrollSessionResult out;
  std::vector<enroll::EnrollFrame> frames;
  const std::int64_t delay = s.subordinateConfig().subordinateDelayOffMasterUs;
  const std::int64_t half = hal::framePeriodUs(s.masterConfig().fps) / 2;
  hal::PooledCapture sub;
  bool haveSub = false, subEnded = false;
  std::size_t incomplete = 0;
  for (;;) {
    hal::PooledCapture m;
    const hal::ReadStatus st = s.recording[0]->next(m);
    if (st == hal::ReadStatus::Corrupt || st == hal::ReadStatus::PoolExhausted) continue;
    if (st != hal::ReadStatus::Ok) break;
    const std::int64_t want = m.capture.deviceTimestampUs + delay;
    while (!subEnded && (!haveSub || sub.capture.deviceTimestampUs < want - half)) {
      hal::PooledCapture next;
      const hal::ReadStatus ss = s.recording[1]->next(next);
      if (ss == hal::ReadStatus::Corrupt || ss == hal::ReadStatus::PoolExhausted) continue;
      if (ss != hal::ReadStatus::Ok) {
        subEnded = true;
        break;
      }
      sub = std::move(next);
      haveSub = true;
    }
    if (!haveSub || std::abs(sub.capture.deviceTimestampUs - want) > half) continue;
    if (out.pairs++ % static_cast<std::size_t>(std::max(1, o.every)) != 0) continue;
    ++out.measured;
    const hal::Capture* caps[2] = {&m.capture, &sub.capture};
    enroll::EnrollFrame f;
    if (!meas.measure(caps, f)) {
      ++incomplete;
      continue;
    }
    if (f.haveLandmarks) ++out.withLandmarks;
    frames.push_back(std::move(f));
  }
  if (out.pairs == 0)
    return core::makeError(dir + ": no synchronous pair of master and subordinate captures");
  if (incomplete * 2 > out.measured)
    return core::makeError(dir + ": " + std::to_string(incomplete) + " of " +
                           std::to_string(out.measured) +
                           " pairs lack colour or depth from a camera (both Kinects, colour and "
                           "depth, are needed)");
  const auto t1 = Clock::now();
  out.measureSeconds = std::chrono::duration<double>(t1 - t0).count();
  const std::string id = o.subjectId.empty()
                             ? std::filesystem::path(dir).lexically_normal().filename().string()
                             : o.subjectId;
  auto r = enroll::enrollFromFrames(*prior, frames, meas.cameras(), id.empty() ? "subject" : id,
                                    o.enroll);
  if (!r.ok()) return core::makeError(dir + ": " + r.error().message);
  out.result = std::move(*r);
  out.fitSeconds = std::chrono::duration<double>(Clock::now() - t1).count();
  return out;
}

std::string enrollReportJson(const EnrollSessionResult& r) {
  const enroll::EnrollReport& e = r.result.report;
  nlohmann::json rej = nlohmann::json::object();
  for (const auto& [why, n] : e.rejected) rej[why] = n;
  nlohmann::json j = {
      {"subject_id", r.result.model.subjectId},
      {"pairs", r.pairs},
      {"frames_measured", r.measured},
      {"frames_with_landmarks", r.withLandmarks},
      {"frames_used", e.framesUsed},
      {"frames_rejected", rej},
      {"skin_bias_mm", e.skinBiasMm},
      {"skin_bias_samples", e.biasSamples},
      {"registration_rms_mm", e.registrationRmsMm},
      {"template_rms_mm", e.templateRmsMm},
      {"template_vertices", e.templateVertices},
      {"motion_deg",
       {{"yaw_left", e.yawLeftDeg},
        {"yaw_right", e.yawRightDeg},
        {"pitch_up", e.pitchUpDeg},
        {"pitch_down", e.pitchDownDeg}}},
      {"fit_rms_mm", e.fitRmsMm},
      {"face_rms_mm", e.faceRmsMm},
      {"face_coverage", e.coverage},
      {"landmark_residual_mm", {{"median", e.landmarkMedianMm}, {"max", e.landmarkMaxMm}}},
      {"scale", e.scale},
      {"vertices", r.result.model.vertices.size()},
      {"time_s", {{"measure", r.measureSeconds}, {"fit", r.fitSeconds}}},
  };
  return j.dump(2) + "\n";
}

std::string enrollSummary(const EnrollSessionResult& r) {
  const enroll::EnrollReport& e = r.result.report;
  std::string rej;
  for (const auto& [why, n] : e.rejected) rej += ", " + std::to_string(n) + " " + why;
  char s[1024];
  std::snprintf(s, sizeof s,
                "%s: %zu of %zu measured frames used (every %zu-th of %zu pairs; %zu with "
                "landmarks%s)\n"
                "  skin bias %.2f mm (%zu samples); registration RMS %.3f mm, template RMS %.3f mm "
                "(%zu cells); turned %.0f/%.0f deg, nodded %.0f/%.0f deg\n"
                "  face RMS %.3f mm (MakeHuman fit %.3f, scale %.3f); coverage %.1f %%; landmarks "
                "to the surface median %.2f, max %.2f mm; %.1f s + %.1f s\n",
                r.result.model.subjectId.c_str(), e.framesUsed, r.measured,
                r.measured ? r.pairs / r.measured : 0, r.pairs, r.withLandmarks, rej.c_str(),
                e.skinBiasMm, e.biasSamples, e.registrationRmsMm, e.templateRmsMm,
                e.templateVertices, e.yawLeftDeg, e.yawRightDeg, e.pitchUpDeg, e.pitchDownDeg,
                e.faceRmsMm, e.fitRmsMm, e.scale, 100 * e.coverage, e.landmarkMedianMm,
                e.landmarkMaxMm, r.measureSeconds, r.fitSeconds);
  return s;
}

}  // namespace nasion::firmware
