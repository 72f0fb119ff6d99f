// hil tests of the synthetic sessions (issue 4): render-geometry consistency, depth against the
// mesh, the detector's success rate on the renders, and the session's files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numeric>

#include "nasion/hal/camera/TriggerTrack.hpp"
#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/sim/session/Device.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/core/Rig.hpp"

namespace nasion::sim {
namespace {

using core::Se3;
using core::Vec3;

landmarks::Detector& detector() {
  static auto d = landmarks::Detector::create();
  EXPECT_TRUE(d.ok());
  return **d;
}

const Subject& subject0() {
  static const Subject b = [] {
    Assets a = defaultAssets();
    auto r = makeSubject(a, 0, detector());
    EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
    return std::move(r.value());
  }();
  return b;
}

// The session all file-level tests read: 4 s of smooth random motion, 1080p, with a reference.
const std::string& session() {
  static const std::string dir = [] {
    const std::string d = ::testing::TempDir() + "/nasion-synth-hil";
    SessionOptions o;
    o.outDir = d;
    o.preset = Preset::Random;
    o.seed = 3;
    o.durationS = 4.0;
    o.triggerTimesS = {0.5, 1.25, 3.0};
    o.reference = true;
    auto s = writeSession(o, subject0());
    EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
    return d;
  }();
  return dir;
}

// The face's viewing angles from a camera at c (S_ref): yaw about the head's superior axis,
// pitch about its lateral axis; 0, 0 when the camera looks straight at the face.
void viewAngles(const Se3& ref_T_head, const Vec3& c, double& yawDeg, double& pitchDeg) {
  const Vec3 v = ref_T_head.inverse().rotation() * (c - ref_T_head.translation()).normalized();
  yawDeg = std::atan2(v.x(), v.y()) * 180 / M_PI;
  pitchDeg = std::atan2(v.z(), std::hypot(v.x(), v.y())) * 180 / M_PI;
}

TEST(Synth, TextureLandmarksLandOnTheProjectedSubjectLandmarks) {
  // Replace the subject's texture by dots at the photograph's 68 landmarks (white Gaussian blobs,
  // sigma 1 texel, on black) and render without noise: each dot's centroid in the image must be
  // where the subject's landmark projects through the camera model, within 0.5 px.
  const Subject& b = subject0();
  // The dot texture has 4x the photograph's resolution, so the dots are sharp (sigma 1 texel =
  // about 0.5 px in the 1080p image) and their centroids well defined.
  constexpr int kUp = 4;
  Subject head = b;
  head.photo.width *= kUp;
  head.photo.height *= kUp;
  head.photo.rgb.assign(static_cast<std::size_t>(head.photo.width) * head.photo.height * 3, 0);
  for (auto& uv : head.photoUv)
    uv = uv * static_cast<float>(kUp) + Eigen::Vector2f::Constant((kUp - 1) * 0.5f);
  for (auto& a : head.albedo) a.setZero();
  for (const auto& l0 : b.photoLandmarks) {
    const Eigen::Vector2f l =
        l0 * static_cast<float>(kUp) + Eigen::Vector2f::Constant((kUp - 1) * 0.5f);
    for (int dy = -4; dy <= 4; ++dy) {
      for (int dx = -4; dx <= 4; ++dx) {
        const int x = static_cast<int>(std::floor(l.x())) + dx,
                  y = static_cast<int>(std::floor(l.y())) + dy;
        if (x < 0 || y < 0 || x >= head.photo.width || y >= head.photo.height) continue;
        const double d2 = std::pow(static_cast<double>(x) - l.x(), 2) +
                          std::pow(static_cast<double>(y) - l.y(), 2);
        auto* p = &head.photo.rgb[(static_cast<std::size_t>(y) * head.photo.width + x) * 3];
        const auto v =
            static_cast<std::uint8_t>(std::min(255.0, p[0] + 250.0 * std::exp(-d2 / 2.0)));
        p[0] = p[1] = p[2] = v;
      }
    }
  }
  auto rig = makeRig();
  ASSERT_TRUE(rig.ok());
  SessionOptions o;
  o.outDir = "/unused";
  o.sensor.colorReadNoise = 0;
  o.sensor.colorShotNoise = 0;
  DeviceRenderer r(*rig, 0, o, head);
  const auto& K = r.colorIntrinsics();
  const Se3 neutral = neutralPose(o.distanceMm);
  // Inner-face landmarks (brows, nose, eyes, mouth): the jaw contour lies on the silhouette.
  std::vector<double> errors, exact, exactMouth;
  for (const double yawDeg : {0.0, 15.0, -10.0}) {
    HeadMotion m;
    m.yawRad = yawDeg * M_PI / 180;
    m.pitchRad = 0.1;
    const Se3 pose = applyMotion(neutral, m);
    r.render(0.0, 0, [&](double, Se3& h, Se3& t) {
      h = pose;
      t = neutral;
    });
    const std::uint8_t* img = r.colorRgb();
    std::vector<core::Vec2> proj(68);
    for (std::size_t i = 0; i < 68; ++i)
      ASSERT_TRUE(core::project(K, r.color_T_ref() * (pose * head.model.landmarks[i]), proj[i]));
    // Exact: the image point where the renderer's texture coordinate equals the photograph's
    // landmark. Among the triangles the rasteriser drew around the projection, the one whose
    // texture-space triangle contains the landmark gives its barycentrics, and the same
    // barycentrics of that triangle's projected vertices give the image point (the rasteriser
    // interpolates linearly in the image, perspective-correctly for attributes; on triangles of a
    // few pixels the difference is far below 0.01 px).
    const auto& R = r.colorRaster();
    const auto screen = R.projected();
    for (std::size_t i = 17; i < 68; ++i) {
      const int cx = static_cast<int>(std::lround(proj[i].x())),
                cy = static_cast<int>(std::lround(proj[i].y()));
      const Vec3 lc = r.color_T_ref() * (pose * head.model.landmarks[i]);
      const Eigen::Vector2f target = b.photoLandmarks[i] * static_cast<float>(kUp) +
                                     Eigen::Vector2f::Constant((kUp - 1) * 0.5f);
      // Where the warp folds (lips), the feature can appear in two triangles: the nearer counts.
      bool found = false, visible = true;
      double best = 1e30;
      for (int y = cy - 2; y <= cy + 2; ++y) {
        for (int x = cx - 2; x <= cx + 2; ++x) {
          const std::size_t px = static_cast<std::size_t>(y) * K.width + x;
          const std::int32_t id = R.surface()[px];
          if (id == kNoSurface || surfaceMesh(id) != 0) continue;
          if (std::abs(x - cx) <= 1 && std::abs(y - cy) <= 1 &&
              std::abs(R.depthMm()[px] - lc.z()) > 3.0)
            visible = false;
          const Triangle& t = head.triangles[surfaceTriangle(id)];
          const Eigen::Vector2f a = head.photoUv[t[0]], bb = head.photoUv[t[1]],
                                c = head.photoUv[t[2]];
          const float det = (bb - a).x() * (c - a).y() - (bb - a).y() * (c - a).x();
          if (std::abs(det) < 1e-12f) continue;
          const float b1 = ((target - a).x() * (c - a).y() - (target - a).y() * (c - a).x()) / det;
          const float b2 =
              ((bb - a).x() * (target - a).y() - (bb - a).y() * (target - a).x()) / det;
          if (b1 < -1e-4f || b2 < -1e-4f || b1 + b2 > 1.0001f) continue;
          const Eigen::Vector2d at =
              (screen[t[0]] * (1 - b1 - b2) + screen[t[1]] * b1 + screen[t[2]] * b2).cast<double>();
          best = std::min(best, (at - proj[i]).norm());
          found = true;
        }
      }
      if (!visible || !found) continue;
      (i < 48 ? exact : exactMouth).push_back(best);
    }
    for (std::size_t i = 17; i < 68; ++i) {
      const core::Vec2 uv = proj[i];
      // Only dots with no other dot within 6 px (the lips' inner and outer points nearly touch).
      bool crowded = false;
      for (std::size_t j = 0; j < 68; ++j)
        crowded = crowded || (j != i && (proj[j] - uv).norm() < 6.0);
      if (crowded) continue;
      // Centroid of the bright blob in a 7x7 window around the projection (background-subtracted).
      double sw = 0, sx = 0, sy = 0;
      const int cx = static_cast<int>(std::lround(uv.x())),
                cy = static_cast<int>(std::lround(uv.y()));
      for (int y = cy - 3; y <= cy + 3; ++y) {
        for (int x = cx - 3; x <= cx + 3; ++x) {
          const double v =
              std::max(0.0, img[(static_cast<std::size_t>(y) * K.width + x) * 3] - 10.0);
          sw += v;
          sx += v * x;
          sy += v * y;
        }
      }
      // Neighbouring dots (lips, eyes) overlap windows; only isolated, visible dots are measured.
      if (sw < 100) continue;  // hidden (self-occluded) dots
      errors.push_back(std::hypot(sx / sw - uv.x(), sy / sw - uv.y()));
    }
  }
  ASSERT_GT(errors.size(), 40u);
  ASSERT_GT(exact.size(), 70u);
  ASSERT_GT(exactMouth.size(), 30u);
  std::sort(errors.begin(), errors.end());
  std::sort(exact.begin(), exact.end());
  std::sort(exactMouth.begin(), exactMouth.end());
  const double median = errors[errors.size() / 2];
  std::printf(
      "[ figure ] texture landmark vs projection, renderer's texture coordinates: brows, nose, "
      "eyes: "
      "median %.3f px, max %.3f px, n=%zu; mouth: median %.3f px, max %.3f px, n=%zu\n",
      exact[exact.size() / 2], exact.back(), exact.size(), exactMouth[exactMouth.size() / 2],
      exactMouth.back(), exactMouth.size());
  std::printf(
      "[ figure ] texture landmark vs projection, dot centroids in the image: median %.3f px, p90 "
      "%.3f px, n=%zu\n",
      median, errors[errors.size() * 9 / 10], errors.size());
  // Every visible landmark: the texture the renderer samples puts the photograph's landmark
  // within 0.5 px of the projected ground truth.
  EXPECT_LT(exact.back(), 0.5);
  EXPECT_LT(exactMouth.back(), 0.5);
  // Dot centroids are biased where the warp bends inside a dot (the lips): median only.
  EXPECT_LT(median, 0.5);
}

TEST(Synth, DepthAgreesWithTheMeshWithinTheNoiseModel) {
  const Subject& b = subject0();
  auto rig = makeRig();
  ASSERT_TRUE(rig.ok());
  const Se3 neutral = neutralPose(700);
  HeadMotion m;
  m.yawRad = 0.2;
  const Se3 pose = applyMotion(neutral, m);
  const auto poseAt = [&](double, Se3& h, Se3& t) {
    h = pose;
    t = neutral;
  };
  // Ground truth by ray casting the subject's PHM (the head above the neck).
  const auto& phm = b.model;
  std::vector<Eigen::Vector3f> inDepth(phm.vertices.size());
  std::vector<Triangle> tris(phm.triangles.begin(), phm.triangles.end());
  for (const bool noisy : {false, true}) {
    SessionOptions o;
    o.outDir = "/unused";
    if (!noisy) {
      o.sensor.depthNoiseAMm = o.sensor.depthNoiseBMm = 0;
      o.sensor.depthSkinBiasMm = 0;
      o.sensor.flyingProbability = 0;
    }
    DeviceRenderer r(*rig, 1, o, b);
    r.render(0.0, 7, poseAt);
    const Se3 d_T_head = r.depth_T_ref() * pose;
    for (std::size_t i = 0; i < inDepth.size(); ++i)
      inDepth[i] = (d_T_head * phm.vertices[i].cast<double>()).cast<float>();
    const auto& K = r.depthIntrinsics();
    std::vector<double> res;
    for (int y = 0; y < K.height && res.size() < 250; y += 3) {
      for (int x = (y * 7) % 11; x < K.width && res.size() < 250; x += 11) {
        const std::uint16_t z = r.depthMm()[static_cast<std::size_t>(y) * K.width + x];
        if (z == 0 || z > 1000) continue;
        core::Vec2 xy;
        ASSERT_TRUE(core::unprojectNormalized(K, core::Vec2(x, y), xy));
        const Vec3 dir = Vec3(xy.x(), xy.y(), 1.0).normalized();
        double t = 0;
        if (!raycast(inDepth, tris, Vec3::Zero(), dir, t)) continue;
        const double zTrue = t * dir.z();
        if (zTrue > 900) continue;
        res.push_back(z - zTrue);
      }
    }
    ASSERT_GT(res.size(), 150u);
    // Robust location and scale (median, 1.4826 MAD): flying pixels at the nose and silhouette
    // edges are outliers by design.
    std::vector<double> sorted = res;
    std::sort(sorted.begin(), sorted.end());
    const double mean = sorted[sorted.size() / 2];
    std::vector<double> dev;
    for (double v : res) dev.push_back(std::abs(v - mean));
    std::sort(dev.begin(), dev.end());
    const double sd = 1.4826 * dev[dev.size() / 2];
    std::printf("[ figure ] depth - mesh (%s): median %.3f mm, robust sd %.3f mm, n=%zu\n",
                noisy ? "noise model" : "noise off", mean, sd, res.size());
    if (!noisy) {
      // Quantisation to 1 mm only (uniform: sd 0.29 mm), plus silhouette pixels of a different
      // depth.
      std::sort(res.begin(), res.end(),
                [](double a, double c) { return std::abs(a) < std::abs(c); });
      EXPECT_LT(std::abs(res[res.size() * 95 / 100]), 0.6);
    } else {
      const double z = 0.7;  // metres: sigma = a + b z^2
      const double sigma = o.sensor.depthNoiseAMm + o.sensor.depthNoiseBMm * z * z;
      const double quant = std::sqrt(sigma * sigma + 1.0 / 12.0);
      EXPECT_NEAR(mean, o.sensor.depthSkinBiasMm, 0.3);
      EXPECT_NEAR(sd, quant, 0.35 * quant);
    }
  }
}

TEST(Synth, DetectorFindsTheFaceInAtLeast99PercentOfFrames) {
  const std::string dir = session();
  auto truth = core::loadPoseCsv(dir + "/truth.csv");
  ASSERT_TRUE(truth.ok()) << truth.error().message;
  auto rig = core::loadRig(dir + "/rig.json");
  ASSERT_TRUE(rig.ok());
  auto srig = makeRig();
  const Subject& b = subject0();
  hal::jpeg::Decoder dec;
  int considered = 0, found = 0;
  std::vector<double> nme;
  for (int d = 0; d < 2; ++d) {
    auto src = hal::RecordedSource::open(dir + (d == 0 ? "/master.mkv" : "/subordinate.mkv"));
    ASSERT_TRUE(src.ok()) << src.error().message;
    const auto K =
        core::colorModeIntrinsics(srig->device[d].color, core::ColorResolution::R1080p).value();
    const Se3 cam_T_ref = d == 0 ? Se3() : rig->ref_T_sub.inverse();
    const Vec3 camInRef = cam_T_ref.inverse().translation();
    std::vector<std::uint8_t> half(960 * 540);
    hal::PooledCapture pc;
    std::size_t k = 0;
    while ((*src)->next(pc) == hal::ReadStatus::Ok) {
      ASSERT_LT(k, truth->size());
      const Se3& pose = (*truth)[k++].ref_T_head;
      double yaw = 0, pitch = 0;
      viewAngles(pose, camInRef, yaw, pitch);
      if (std::abs(yaw) > 30 || std::abs(pitch) > 20) continue;
      ++considered;
      const auto& c = pc.capture.color;
      ASSERT_EQ(dec.decodeScaled({c.data, c.size}, 2, hal::jpeg::PixelFormat::Gray8, half.data(),
                                 half.size(), 960)
                    .status,
                hal::jpeg::DecodeStatus::Ok);
      // The detector's default use in acquisition: half resolution, roll search up to 40 deg.
      const auto faces = detector().detect({half.data(), 960, 540, 960}, 0, 0.3, 40.0f);
      if (faces.empty()) {
        std::printf("  miss: device %d frame %zu yaw %.1f pitch %.1f: no face\n", d, k - 1, yaw,
                    pitch);
        continue;
      }
      landmarks::Face f = faces[0];
      for (auto& p : f.points)
        p = {2 * p.x + 0.5f, 2 * p.y + 0.5f};  // half-res pixel centres -> full
      // Normalised mean error against the projected truth, over the inter-ocular distance.
      double sum = 0;
      core::Vec2 eyeL = core::Vec2::Zero(), eyeR = core::Vec2::Zero();
      for (std::size_t i = 0; i < 68; ++i) {
        core::Vec2 uv;
        ASSERT_TRUE(core::project(K, cam_T_ref * (pose * b.model.landmarks[i]), uv));
        if (i == 36) eyeL = uv;
        if (i == 45) eyeR = uv;
        sum += std::hypot(f.points[i].x - uv.x(), f.points[i].y - uv.y());
      }
      const double e = sum / 68 / (eyeR - eyeL).norm();
      nme.push_back(e);
      if (e < 0.1)
        ++found;
      else
        std::printf("  miss: device %d frame %zu yaw %.1f pitch %.1f: NME %.3f\n", d, k - 1, yaw,
                    pitch, e);
    }
  }
  ASSERT_GT(considered, 150);
  std::sort(nme.begin(), nme.end());
  const double rate = 100.0 * found / considered;
  std::printf("[ figure ] detection on renders: %d/%d frames (%.2f %%), median NME %.4f\n", found,
              considered, rate, nme.empty() ? 0.0 : nme[nme.size() / 2]);
  EXPECT_GE(rate, 99.0);
}

TEST(Synth, SessionFilesAreCompleteAndConsistent) {
  const std::string dir = session();
  for (const char* f :
       {"master.mkv", "subordinate.mkv", "truth.csv", "rig.json", "session.json", "reference.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  auto truth = core::loadPoseCsv(dir + "/truth.csv");
  ASSERT_TRUE(truth.ok());
  ASSERT_EQ(truth->size(), 120u);
  auto m = hal::RecordedSource::open(dir + "/master.mkv");
  auto s = hal::RecordedSource::open(dir + "/subordinate.mkv");
  ASSERT_TRUE(m.ok() && s.ok());
  EXPECT_EQ((*m)->info().config.syncMode, hal::WiredSyncMode::Master);
  EXPECT_EQ((*s)->info().config.syncMode, hal::WiredSyncMode::Subordinate);
  EXPECT_EQ((*s)->info().config.subordinateDelayOffMasterUs, 160);
  EXPECT_FALSE((*m)->info().calibrationJson.empty());
  hal::PooledCapture a, c;
  std::size_t k = 0;
  while ((*m)->next(a) == hal::ReadStatus::Ok) {
    ASSERT_EQ((*s)->next(c), hal::ReadStatus::Ok);
    ASSERT_LT(k, truth->size());
    EXPECT_EQ(a.capture.deviceTimestampUs, (*truth)[k].tUs);  // truth at the master's device time
    EXPECT_EQ(c.capture.deviceTimestampUs - a.capture.deviceTimestampUs, 160);
    EXPECT_EQ(a.capture.depth.width, 640);
    EXPECT_EQ(a.capture.color.width, 1920);
    ++k;
  }
  EXPECT_EQ(k, 120u);
  hal::DataEvent ev[16];
  const std::size_t n = (*m)->drainEvents(ev);
  ASSERT_EQ(n, 3u);
  const double expected[] = {0.5, 1.25, 3.0};
  for (std::size_t i = 0; i < n; ++i) {
    hal::TriggerRecord t;
    ASSERT_TRUE(hal::decodeTrigger({ev[i].payload, ev[i].size}, t));
    EXPECT_EQ(t.index, i);
    EXPECT_EQ(ev[i].deviceTimestampUs,
              kFirstTimestampUs + static_cast<std::int64_t>(expected[i] * 1e6));
  }
  // The PHM: landmarks and named points on the subject's surface; 10-20 layout sanity.
  const auto& model = subject0().model;
  ASSERT_TRUE(phm::savePhm(model, dir + "/subject.phm").ok());
  auto back = phm::loadPhm(dir + "/subject.phm");
  ASSERT_TRUE(back.ok());
  for (const char* name :
       {"nasion", "inion", "lpa", "rpa", "Fpz", "Fp1", "Fp2", "F7", "F3", "Fz", "F4", "F8", "T7",
        "C3",     "Cz",    "C4",  "T8",  "P7",  "P3",  "Pz",  "P4", "P8", "O1", "Oz", "O2"})
    ASSERT_NE(back->find(name), nullptr) << name;
  EXPECT_LT(back->find("nasion")->pMm.norm(), 1e-3);  // S_head origin
  EXPECT_LT(back->find("lpa")->pMm.x(), -50);         // RAS: left is -x
  EXPECT_GT(back->find("rpa")->pMm.x(), 50);
  EXPECT_LT(back->find("inion")->pMm.y(), -150);  // posterior
  EXPECT_GT(back->find("Cz")->pMm.z(), back->find("Fz")->pMm.z());
  EXPECT_LT(back->find("Fp1")->pMm.x(), 0);
  EXPECT_GT(back->find("Fp2")->pMm.x(), 0);
  const double bitragion = (back->find("rpa")->pMm - back->find("lpa")->pMm).norm();
  std::printf("[ figure ] subject 0: preauricular width %.1f mm, nasion-inion %.1f mm\n", bitragion,
              back->find("inion")->pMm.norm());
  EXPECT_GT(bitragion, 120);
  EXPECT_LT(bitragion, 170);
  // The reference tracker: its own clock (offset) and rate.
  auto ref = core::loadPoseCsv(dir + "/reference.csv");
  ASSERT_TRUE(ref.ok());
  EXPECT_EQ(ref->size(), 80u);  // 20 Hz x 4 s
  EXPECT_EQ((*ref)[0].tUs, 1'234'500);
}

TEST(Synth, SameOptionsGiveTheSameBytes) {
  const auto write = [&](const std::string& d, std::uint64_t seed) {
    SessionOptions o;
    o.outDir = d;
    o.preset = Preset::Facescan;
    o.color = core::ColorResolution::R720p;
    o.durationS = 0.3;
    o.seed = seed;
    o.triggerTimesS = {0.1};
    o.occlusions.push_back({0.1, 0.1, Occlusion::Kind::Hand});
    ASSERT_TRUE(writeSession(o, subject0()).ok());
  };
  const std::string a = ::testing::TempDir() + "/nasion-det-a",
                    b = ::testing::TempDir() + "/nasion-det-b",
                    c = ::testing::TempDir() + "/nasion-det-c";
  write(a, 9);
  write(b, 9);
  write(c, 10);
  const auto bytes = [](const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    return std::vector<char>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  };
  for (const char* f : {"master.mkv", "subordinate.mkv", "truth.csv", "rig.json", "session.json"}) {
    const auto x = bytes(a + "/" + f);
    EXPECT_FALSE(x.empty()) << f;
    EXPECT_TRUE(x == bytes(b + "/" + f)) << f << " differs between identical runs";
  }
  EXPECT_FALSE(bytes(a + "/master.mkv") == bytes(c + "/master.mkv"))
      << "the seed changes the noise";
}

}  // namespace
}  // namespace nasion::sim
