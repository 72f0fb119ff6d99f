// tracking/track: the tracker's decisions on exact synthetic frames (the face of
// tracking/core/testing, depth rendered at the true pose, landmarks projected from it): its
// gates, its fallback to depth alone when the landmarks fail, its acquisition seed, and no heap
// allocation while tracking. The landmarks are handed in (Tracker::track with FittedLandmarks):
// the detector is not what these tests are about (unit.landmarks, hil.tracking).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "AllocationCounter.hpp"
#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"
#include "nasion/tracking/testing/SyntheticFace.hpp"
#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::track {
namespace {

namespace ct = core::test;

constexpr std::int64_t kT0 = 1'000'000;  // us
constexpr std::int64_t kDt = 33'333;     // 30 fps

landmarks::Detector& detector() {
  static auto d = landmarks::Detector::create();
  EXPECT_TRUE(d.ok());
  return **d;
}

// One frame: its true pose, both depth renders and the landmarks in both color cameras.
struct Frame {
  Se3 truth;
  std::vector<std::uint16_t> depth[2];
  FittedLandmarks landmarks;
  CameraInput in[2];
};

struct World {
  ct::FaceMesh mesh = ct::syntheticFace();
  ct::SyntheticRig synthetic = ct::syntheticRig();
  phm::HeadModel phm = ct::headModel<phm::HeadModel>(mesh);
  RigViews rig;   // the tracker's (the calibration)
  RigViews seen;  // the rig the frames are rendered with (the subordinate bumped, or the same)
  // bump: the subordinate's move since calibration, in its color frame (ref_T_sub * bump).
  explicit World(const Se3& bump = Se3()) {
    for (int c = 0; c < 2; ++c) {
      rig.color[c] = synthetic.color[c];
      rig.depth[c] = synthetic.depth[c];
    }
    seen = rig;
    const Se3 depth_T_color = rig.depth[1].cam_T_ref * rig.color[1].cam_T_ref.inverse();
    seen.color[1].cam_T_ref = bump.inverse() * rig.color[1].cam_T_ref;
    seen.depth[1].cam_T_ref = depth_T_color * seen.color[1].cam_T_ref;
  }

  // The head at the k-th pose of a slow sway (0.5 mm and 0.1 deg per frame), or moved by an extra
  // offsetMm. Landmarks: exact, or each displaced by up to wrongMm in 3D (a consistently wrong
  // fit, as of a face turned too far: the same in both cameras).
  Frame frame(int k, double wrongMm = 0.0, bool withDepth = true,
              const Vec3& offsetMm = Vec3::Zero()) const {
    Frame f;
    f.truth = ct::facingRig(Vec3(150 + 0.5 * k, -10, 650) + offsetMm, 0.1 + 0.0017 * k);
    core::SplitMix64 rng{static_cast<std::uint64_t>(k) + 101};
    std::array<Vec3, 68> wrong = mesh.landmarks;
    for (Vec3& p : wrong) p += wrongMm * Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric());
    for (int c = 0; c < 2; ++c) {
      if (withDepth) f.depth[c] = ct::renderDepth(mesh, seen.depth[c], f.truth);
      f.in[c].color = true;
      f.in[c].depth = withDepth ? f.depth[c].data() : nullptr;
      f.landmarks.have[c] = true;
      for (std::size_t i = 0; i < 68; ++i) {
        Vec2 uv;
        EXPECT_TRUE(
            core::project(seen.color[c].K, seen.color[c].cam_T_ref * (f.truth * wrong[i]), uv));
        f.landmarks.points[c][i] = {static_cast<float>(uv.x()), static_cast<float>(uv.y())};
      }
    }
    return f;
  }
};

const World& world() {
  static const World w;
  return w;
}

TrackResult track(Tracker& t, int k, const Frame& f) {
  return t.track(kT0 + k * kDt, f.in, f.landmarks);
}

TEST(Tracker, AcquiresThenTracksExactFrames) {
  const World& w = world();
  Tracker t({}, w.rig, w.phm, detector());
  const Frame f0 = w.frame(0);
  const TrackResult a = track(t, 0, f0);
  ASSERT_TRUE(a.valid) << a.reason;
  EXPECT_EQ(a.outcome, Outcome::Acquired);
  EXPECT_EQ(a.degraded, 0);
  EXPECT_EQ(a.quality.landmarks, 2 * 51);
  EXPECT_GT(a.quality.depthPoints, 1000);
  EXPECT_TRUE(ct::posesNear(a.ref_T_head, f0.truth, 0.3, 0.1 * M_PI / 180));
  for (int k = 1; k < 5; ++k) {
    const Frame f = w.frame(k);
    const TrackResult r = track(t, k, f);
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_EQ(r.outcome, Outcome::Tracked);
    EXPECT_TRUE(ct::posesNear(r.ref_T_head, f.truth, 0.3, 0.1 * M_PI / 180));
  }
}

struct GateCase {
  const char* name;
  void (*edit)(TrackerConfig&);
  const char* reason;
};

// A pose that fails a gate is published as not valid, with the gate's name; at acquisition the
// tracker forgets it (no prediction follows).
TEST(Tracker, APoseFailingAGateIsNotValid) {
  const World& w = world();
  const GateCase cases[] = {
      {"reprojection", [](TrackerConfig& c) { c.maxReprojRmsPx = 1e-3; }, "landmark reprojection"},
      {"icp", [](TrackerConfig& c) { c.maxIcpRmsMm = 1e-3; }, "depth residual"},
      {"inliers", [](TrackerConfig& c) { c.minInlierRatio = 1.01; }, "depth inliers"},
      {"sigma", [](TrackerConfig& c) { c.maxSigmaMm = 1e-6; }, "uncertainty"},
  };
  const Frame f0 = w.frame(0);
  for (const GateCase& g : cases) {
    SCOPED_TRACE(g.name);
    TrackerConfig c;
    g.edit(c);
    Tracker t(c, w.rig, w.phm, detector());
    const TrackResult r = track(t, 0, f0);
    EXPECT_FALSE(r.valid);
    EXPECT_EQ(r.outcome, Outcome::Rejected);
    EXPECT_STREQ(r.reason, g.reason);
    EXPECT_TRUE(ct::posesNear(r.ref_T_head, f0.truth, 0.3, 0.1 * M_PI / 180))
        << "the pose is right; the gate's limit is what is not met";
    Se3 p;
    EXPECT_FALSE(t.predict(kT0 + kDt, p)) << "a rejected acquisition leaves no prediction";
  }
}

TEST(Tracker, AJumpFromThePredictionIsNotValidAndIsNotRemembered) {
  const World& w = world();
  TrackerConfig c;
  c.maxJumpMm = 3.0;
  Tracker t(c, w.rig, w.phm, detector());
  const TrackResult a = track(t, 0, w.frame(0));
  ASSERT_TRUE(a.valid) << a.reason;
  const Frame jumped = w.frame(1, 0.0, true, Vec3(6, 0, 0));
  const TrackResult r = track(t, 1, jumped);
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.outcome, Outcome::Rejected);
  EXPECT_STREQ(r.reason, "jump from the prediction");
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, jumped.truth, 0.3, 0.1 * M_PI / 180));
  Se3 p;
  ASSERT_TRUE(t.predict(kT0 + 2 * kDt, p)) << "still tracking: the prediction holds";
  EXPECT_TRUE(ct::posesNear(p, a.ref_T_head, 1e-9, 1e-12)) << "from the last valid pose only";
}

TEST(Tracker, TheStudysMethodsGetOnlyTheLandmarkGate) {
  const World& w = world();
  TrackerConfig c;
  c.method = Method::StereoPhm;
  c.maxSigmaMm = 1e-6;
  Tracker t(c, w.rig, w.phm, detector());
  const Frame f0 = w.frame(0);
  const TrackResult r = track(t, 0, f0);
  EXPECT_TRUE(r.valid) << r.reason;
  EXPECT_LT(r.quality.icpRmsMm, 0) << "no depth term";
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, f0.truth, 0.3, 0.1 * M_PI / 180));
}

// While tracking, landmarks that fail their gate give way to the depth term alone: a valid pose
// flagged kLandmarksUnusable (DEGRADED_DEPTH_ONLY on DDS).
TEST(Tracker, FallsBackToDepthAloneWhenTheLandmarksFail) {
  const World& w = world();
  Tracker t({}, w.rig, w.phm, detector());
  ASSERT_TRUE(track(t, 0, w.frame(0)).valid);
  const Frame bad = w.frame(1, 10.0);
  const TrackResult r = track(t, 1, bad);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.outcome, Outcome::Tracked);
  EXPECT_EQ(r.degraded, kLandmarksUnusable);
  EXPECT_EQ(r.quality.landmarks, 0);
  EXPECT_EQ(r.quality.reprojRmsPx, -1);
  EXPECT_GT(r.quality.depthPoints, 1000);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, bad.truth, 0.3, 0.1 * M_PI / 180));
  // Good landmarks again: fused, not flagged.
  const TrackResult back = track(t, 2, w.frame(2));
  ASSERT_TRUE(back.valid) << back.reason;
  EXPECT_EQ(back.degraded, 0);
  EXPECT_GT(back.quality.landmarks, 0);
}

// A face nearer than the depth cameras' range (NFOV unbinned reads nothing under 500 mm): they
// read only a sliver at its far edge, long (grazing skin, flying pixels). Those residuals would
// bend the pose; the pose is the landmarks' alone, flagged kDepthOutOfRange, not valid (with the
// reason) unless landmarksOnlyValid, and the fused pose returns with the depth.
TEST(Tracker, AFaceTheDepthCamerasBarelyMeasureIsTrackedFromTheLandmarksAndFlagged) {
  const World& w = world();
  TrackerConfig valid;
  valid.landmarksOnlyValid = true;
  Tracker t(valid, w.rig, w.phm, detector());
  ASSERT_TRUE(track(t, 0, w.frame(0)).valid);
  Frame near = w.frame(1);
  for (std::vector<std::uint16_t>& d : near.depth) {
    std::uint16_t lo = 65535, hi = 0;
    for (const std::uint16_t v : d)
      if (v != 0) lo = std::min(lo, v), hi = std::max(hi, v);
    ASSERT_LT(lo, hi);
    const int keep = hi - (hi - lo) / 10;
    for (std::uint16_t& v : d) v = v > keep ? static_cast<std::uint16_t>(v + 12) : 0;
  }
  const TrackResult r = track(t, 1, near);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.degraded, kDepthOutOfRange);
  EXPECT_LT(r.quality.icpRmsMm, 0) << "no depth term";
  EXPECT_GT(r.quality.depthCoverage, 0) << "the sliver is measured";
  EXPECT_LT(r.quality.depthCoverage, TrackerConfig{}.minDepthCoverage);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, near.truth, 0.3, 0.1 * M_PI / 180));
  {
    Tracker d({}, w.rig, w.phm, detector());
    ASSERT_TRUE(track(d, 0, w.frame(0)).valid);
    const TrackResult byDefault = track(d, 1, near);
    EXPECT_FALSE(byDefault.valid);
    EXPECT_STREQ(byDefault.reason, "face nearer than the depth range");
    EXPECT_EQ(byDefault.degraded, kDepthOutOfRange);
    EXPECT_TRUE(ct::posesNear(byDefault.ref_T_head, near.truth, 0.3, 0.1 * M_PI / 180));
  }
  {
    TrackerConfig off;
    off.minDepthCoverage = 0;  // the sliver's residuals kept, as before this gate existed
    Tracker o(off, w.rig, w.phm, detector());
    ASSERT_TRUE(track(o, 0, w.frame(0)).valid);
    const TrackResult bent = track(o, 1, near);
    EXPECT_EQ(bent.degraded & kDepthOutOfRange, 0);
    EXPECT_TRUE(!bent.valid || !ct::posesNear(bent.ref_T_head, near.truth, 0.3, 0.1 * M_PI / 180))
        << "the sliver alone must be what this test is about";
  }
  const TrackResult back = track(t, 2, w.frame(2));
  ASSERT_TRUE(back.valid) << back.reason;
  EXPECT_EQ(back.degraded, 0);
  EXPECT_GT(back.quality.depthCoverage, 0.5);
}

TEST(Tracker, NoFallbackWhenAcquiringOrWhenDepthAloneFailsItsTighterGates) {
  const World& w = world();
  {
    Tracker t({}, w.rig, w.phm, detector());
    const TrackResult r = track(t, 0, w.frame(0, 10.0));
    EXPECT_FALSE(r.valid) << "without a prediction the start pose came from those landmarks";
    EXPECT_STREQ(r.reason, "landmark reprojection");
    EXPECT_EQ(r.degraded & kLandmarksUnusable, 0);
  }
  TrackerConfig c;
  c.fallbackMaxSigmaMm = 1e-6;
  Tracker t(c, w.rig, w.phm, detector());
  ASSERT_TRUE(track(t, 0, w.frame(0)).valid);
  const TrackResult r = track(t, 1, w.frame(1, 10.0));
  EXPECT_FALSE(r.valid);
  EXPECT_STREQ(r.reason, "landmark reprojection");
  EXPECT_EQ(r.degraded & kLandmarksUnusable, 0);
}

bool fullFrame(const Roi& r, const View& v) {
  return r.scale == 2 && r.x == 0 && r.y == 0 && r.width == v.K.width && r.height == v.K.height;
}

// An acquisition that fails only its landmark gate leaves a seed: the next frame's regions are
// full-resolution ones around it (not a prediction); used once, within maxCoastS.
TEST(Tracker, AnAcquisitionFailingOnlyItsLandmarkGateSeedsTheNextFrame) {
  const World& w = world();
  Tracker t({}, w.rig, w.phm, detector());
  Roi rois[2];
  t.planRois(kT0, rois);
  EXPECT_TRUE(fullFrame(rois[0], w.rig.color[0]) && fullFrame(rois[1], w.rig.color[1]));
  const Frame bad = w.frame(0, 10.0);
  const TrackResult r = track(t, 0, bad);
  ASSERT_FALSE(r.valid);
  ASSERT_STREQ(r.reason, "landmark reprojection");
  Se3 p;
  EXPECT_FALSE(t.predict(kT0 + kDt, p)) << "a seed is not a prediction";
  t.planRois(kT0 + kDt, rois);
  for (int c = 0; c < 2; ++c) {
    SCOPED_TRACE(c);
    EXPECT_EQ(rois[c].scale, 1);
    EXPECT_TRUE(rois[c].wanted);
    EXPECT_LT(rois[c].width, w.rig.color[c].K.width / 2);
    Vec2 nose;
    ASSERT_TRUE(core::project(w.rig.color[c].K,
                              w.rig.color[c].cam_T_ref * (bad.truth * w.mesh.landmarks[30]), nose));
    EXPECT_GE(nose.x(), rois[c].x);
    EXPECT_LE(nose.x(), rois[c].x + rois[c].width);
    EXPECT_GE(nose.y(), rois[c].y);
    EXPECT_LE(nose.y(), rois[c].y + rois[c].height);
  }
  t.planRois(kT0 + 16 * kDt, rois);  // 0.53 s > maxCoastS
  EXPECT_TRUE(fullFrame(rois[0], w.rig.color[0])) << "an old seed is not used";
  // The seeded frame acquires as usual.
  const TrackResult next = track(t, 1, w.frame(1));
  ASSERT_TRUE(next.valid) << next.reason;
  EXPECT_EQ(next.outcome, Outcome::Acquired);
}

TEST(Tracker, TheSeedIsUsedOnceAndNeedsTheDepthGates) {
  const World& w = world();
  Roi rois[2];
  {
    Tracker t({}, w.rig, w.phm, detector());
    ASSERT_FALSE(track(t, 0, w.frame(0, 10.0)).valid);
    CameraInput none[2];
    const TrackResult r = t.track(kT0 + kDt, none, FittedLandmarks{});
    EXPECT_EQ(r.outcome, Outcome::NoFace);
    t.planRois(kT0 + 2 * kDt, rois);
    EXPECT_TRUE(fullFrame(rois[0], w.rig.color[0])) << "the seed went with the frame after it";
  }
  Tracker t({}, w.rig, w.phm, detector());
  const TrackResult r = track(t, 0, w.frame(0, 10.0, false));  // no depth: nothing found the face
  ASSERT_FALSE(r.valid);
  t.planRois(kT0 + kDt, rois);
  EXPECT_TRUE(fullFrame(rois[0], w.rig.color[0]) && fullFrame(rois[1], w.rig.color[1]));
}

TEST(Tracker, TrackingAndItsFallbackAllocateNothing) {
  const World& w = world();
  std::vector<Frame> frames;
  frames.reserve(12);
  for (int k = 0; k < 12; ++k) frames.push_back(w.frame(k, k % 4 == 3 ? 10.0 : 0.0));
  Tracker t({}, w.rig, w.phm, detector());
  ASSERT_TRUE(track(t, 0, frames[0]).valid);
  int fallbacks = 0;
  std::uint64_t allocations = 0;
  for (int k = 1; k < 12; ++k) {
    const nasion::test::AllocationScope scope;
    const TrackResult r = track(t, k, frames[static_cast<std::size_t>(k)]);
    allocations += scope.count();
    EXPECT_TRUE(r.valid) << k << ": " << r.reason;
    if (r.degraded & kLandmarksUnusable) ++fallbacks;
  }
  EXPECT_EQ(fallbacks, 3);
  EXPECT_EQ(allocations, 0u);
}

// --- The rig check (RigCheck.hpp) ---

constexpr double kRad = M_PI / 180.0;

Se3 rigDelta(double rotDeg, double shiftMm) {
  return Se3(core::expSo3(Vec3(0, rotDeg * kRad, 0)), Vec3(shiftMm, 0, 0));
}

TEST(RigMonitor, TheMedianIgnoresOutliersAndTheDecisionNeedsAFullWindow) {
  RigCheckConfig c;
  c.minSamples = 8;
  c.sinceStart = false;  // the disagreement itself
  RigMonitor m(c);
  const Vec3 head(170, -10, 650);
  core::SplitMix64 rng{7};
  // Agreeing cameras: noise of 0.3 mm and 0.05 deg, and one fit in five wildly wrong.
  for (int i = 0; i < 60; ++i) {
    const bool outlier = i % 5 == 4;
    const Se3 d(core::expSo3(Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) *
                             (outlier ? 3.0 : 0.05) * kRad),
                Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) * (outlier ? 20.0 : 0.3));
    m.add(kT0 + i * 100'000, d);
    const RigConsistency& r = m.update(kT0 + i * 100'000, head);
    if (r.samples < c.minSamples) {
      EXPECT_LT(r.displacementMm, 0) << "no figure before the window holds minSamples";
    }
    EXPECT_FALSE(r.suspect) << i << ": " << r.displacementMm << " mm " << r.rotationDeg << " deg";
  }
  EXPECT_LT(m.state().displacementMm, 0.8);
  EXPECT_LT(m.state().rotationDeg, 0.15);
  EXPECT_EQ(m.state().samples, 21) << "a 2 s window at 10 samples per second";
}

// The depth cameras' agreement is an alignment of face surfaces: each sample's rotation is noisy
// (0.5 deg here) about the face, not about the master camera, so its translation in S_ref is
// mostly that rotation's lever arm. The window's median is taken about the head: samples that
// turn about it read no displacement there. Medians of log() components taken one by one (as
// before) mix one sample's rotation with another's lever arm: 1.5 mm at the head for these samples,
// up to 2.2 mm for gaussian noise of 0.5 deg, and a sound rig flagged in the robustness bench's
// harsh case (3 mm).
TEST(RigMonitor, RotationNoiseAboutTheHeadIsNoDisplacementThere) {
  RigCheckConfig c;
  c.sinceStart = false;
  RigMonitor m(c);
  const Vec3 head(170, -10, 650);
  const double a = 0.5 * kRad;
  const Vec3 turns[] = {{-a, -a, 0}, {0, 0, a}, {a, a, 0}, {a, -a, 0}};
  std::vector<core::Vec6> xi;
  for (int i = 0; i < 21; ++i) {
    const core::Quat q = core::expSo3(turns[i % 4]);
    const Se3 d(q, head - q * head);  // a turn about the head: nothing moves there
    m.add(kT0 + i * 100'000, d);
    m.update(kT0 + i * 100'000, head);
    xi.push_back(d.log());
  }
  EXPECT_LT(m.state().displacementMm, 0.05) << "every sample turns about the head";
  EXPECT_NEAR(m.state().rotationDeg, 0.5, 1e-6) << "and the per-axis median turn is kept";
  core::Vec6 med;
  std::vector<double> v;
  for (int k = 0; k < 6; ++k) {
    v.clear();
    for (const core::Vec6& x : xi) v.push_back(x(k));
    std::nth_element(v.begin(), v.begin() + 10, v.end());
    med(k) = v[10];
  }
  EXPECT_GT((Se3::exp(med) * head - head).norm(), 1.0) << "the per-component median of log()";
}

TEST(RigMonitor, ARotationOrAShiftOverItsLimitIsSuspectAndOnlyAgreementClearsIt) {
  const Vec3 head(170, -10, 650);
  struct Case {
    const char* name;
    Se3 delta;
    bool suspect;
  };
  // Rotations about the head itself (no displacement there), shifts (displacement alone).
  const auto about = [&](double deg) {
    const core::Quat q = core::expSo3(Vec3(0, deg * kRad, 0));
    return Se3(q, head - q * head);
  };
  const Case cases[] = {{"0.5 deg", about(0.5), true},
                        {"2 mm", rigDelta(0, 2.0), true},
                        {"0.2 deg", about(0.2), false},
                        {"1 mm", rigDelta(0, 1.0), false}};
  RigCheckConfig absolute;
  absolute.sinceStart = false;
  for (const Case& k : cases) {
    SCOPED_TRACE(k.name);
    RigMonitor m(absolute);
    std::int64_t t = kT0;
    for (int i = 0; i < 30; ++i, t += 100'000) {
      m.add(t, k.delta);
      m.update(t, head);
    }
    EXPECT_EQ(m.state().suspect, k.suspect);
    EXPECT_NEAR(m.state().rotationDeg, core::logSo3(k.delta.rotation()).norm() / kRad, 1e-6);
    // Back to agreement: the window fills with it and the flag clears; samples running out
    // (no face) leave the decision as it was.
    for (int i = 0; i < 30; ++i, t += 100'000) {
      m.add(t, Se3());
      m.update(t, head);
    }
    EXPECT_FALSE(m.state().suspect);
    RigMonitor latched(absolute);
    for (int i = 0; i < 30; ++i, t += 100'000) {
      latched.add(t, k.delta);
      latched.update(t, head);
    }
    EXPECT_EQ(latched.update(t + 10'000'000, head).suspect, k.suspect);
    EXPECT_EQ(latched.state().samples, 0);
  }
}

// The reference: single-camera fits biased by a PHM's shape error disagree by 2 deg and 4 mm on a
// sound rig, steadily; judged since the first full window, that is no bump, and a 0.5 deg bump
// on top of it is.
TEST(RigMonitor, SinceTheStartABiasIsNoBumpAndABumpOnTopOfItIs) {
  const Vec3 head(170, -10, 650);
  const Se3 bias(core::expSo3(Vec3(0.6, -1.5, 1.2) * kRad), Vec3(2.5, -3.0, 1.0));
  const auto about = [&](double deg) {
    const core::Quat q = core::expSo3(Vec3(0, deg * kRad, 0));
    return Se3(q, head - q * head);
  };
  core::SplitMix64 rng{11};
  const auto noisy = [&](const Se3& d) {
    return Se3(core::expSo3(Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 0.05 * kRad),
               Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 0.3) *
           d;
  };
  for (const bool bump : {false, true}) {
    SCOPED_TRACE(bump ? "bumped at 4 s" : "sound rig");
    RigMonitor m;  // sinceStart, the default
    int flaggedBefore = 0, firstAfter = -1;
    for (int i = 0; i < 100; ++i) {  // 10 s at 10 samples a second
      const std::int64_t t = kT0 + i * 100'000;
      const bool after = bump && i >= 40;
      m.add(t, noisy(after ? about(0.5) * bias : bias));
      const RigConsistency& r = m.update(t, head);
      if (i < 18) {  // 1.8 s: nine tenths of the 2 s window
        EXPECT_FALSE(r.referenced) << i << ": the reference needs a full window";
      }
      if (!after && r.suspect) ++flaggedBefore;
      if (after && r.suspect && firstAfter < 0) firstAfter = i - 40;
    }
    EXPECT_TRUE(m.state().referenced);
    EXPECT_NEAR(core::logSo3(m.reference().rotation()).norm() / kRad,
                core::logSo3(bias.rotation()).norm() / kRad, 0.1);
    EXPECT_EQ(flaggedBefore, 0) << "a steady bias is no bump";
    if (bump) {
      EXPECT_GE(firstAfter, 5) << "the median moves once half the window holds the bump";
      EXPECT_LE(firstAfter, 15);
      EXPECT_NEAR(m.state().rotationDeg, 0.5, 0.1);
    } else {
      EXPECT_EQ(firstAfter, -1);
      EXPECT_LT(m.state().rotationDeg, 0.1);
    }
  }
  // Judged absolutely, the same bias is a suspect rig: why sinceStart is the default.
  RigCheckConfig absolute;
  absolute.sinceStart = false;
  RigMonitor a(absolute);
  for (int i = 0; i < 30; ++i) {
    a.add(kT0 + i * 100'000, bias);
    a.update(kT0 + i * 100'000, head);
  }
  EXPECT_TRUE(a.state().suspect);
}

TEST(RigMonitor, KeepsItsNewestSamplesBeyondItsCapacity) {
  RigCheckConfig c;
  c.windowS = 1e3;
  c.sinceStart = false;
  RigMonitor m(c);
  for (std::size_t i = 0; i < RigMonitor::kCapacity; ++i)
    m.add(kT0 + static_cast<std::int64_t>(i), rigDelta(0, 0));
  for (std::size_t i = 0; i < RigMonitor::kCapacity / 2 + 1; ++i)
    m.add(kT0 + 1000 + static_cast<std::int64_t>(i), rigDelta(1.0, 0));
  const RigConsistency& r = m.update(kT0 + 2000, Vec3(0, 0, 700));
  EXPECT_EQ(r.samples, static_cast<int>(RigMonitor::kCapacity));
  EXPECT_NEAR(r.rotationDeg, 1.0, 1e-6) << "the newer half is the majority";
}

// Frames through the tracker with the subordinate where the calibration says (nominal) or turned
// and shifted since: the single-camera fits disagree by the bump itself, the monitor flags it
// within its window, and (invalidate) the poses are published as not valid while the tracker
// keeps tracking.
TEST(Tracker, TheRigCheckFlagsABumpedSubordinateAndNotANominalRig) {
  TrackerConfig c;
  c.rigCheck.enabled = true;
  c.rigCheck.everyFrames = 1;
  c.rigCheck.sinceStart = false;  // rigs bumped from the first frame; the exact PHM
  const World& nominal = world();
  const World bumped(rigDelta(0.5, 0.0));
  const World shifted(Se3(core::Quat::Identity(), Vec3(0, 0, 2.0)));  // along the optical axis
  struct Case {
    const char* name;
    const World* w;
    bool suspect;
  };
  for (const Case& k : {Case{"nominal", &nominal, false}, Case{"0.5 deg yaw", &bumped, true},
                        Case{"2 mm along z", &shifted, true}}) {
    SCOPED_TRACE(k.name);
    for (const bool invalidate : {true, false}) {
      c.rigCheck.invalidate = invalidate;
      Tracker t(c, k.w->rig, k.w->phm, detector());
      int firstSuspect = -1, tracked = 0;
      RigConsistency last;
      for (int k2 = 0; k2 < 75; ++k2) {
        const TrackResult r = track(t, k2, k.w->frame(k2));
        if (r.outcome == Outcome::Tracked) ++tracked;
        last = r.rig;
        const bool flagged = (r.degraded & kCalibrationSuspect) != 0;
        EXPECT_EQ(flagged, r.rig.suspect);
        if (flagged && firstSuspect < 0) firstSuspect = k2;
        if (flagged) {
          EXPECT_EQ(r.valid, !invalidate);
          if (invalidate) {
            EXPECT_STREQ(r.reason, "calibration suspect");
          }
        }
      }
      EXPECT_EQ(tracked, 74) << "a suspect rig does not stop the tracker";
      EXPECT_EQ(last.suspect, k.suspect);
      if (k.suspect) {
        EXPECT_GE(firstSuspect, 7) << "not before the window holds minSamples (frames 0..7)";
        EXPECT_LE(firstSuspect, 40) << "within 1.3 s at 30 fps";
      }
      std::printf("[ figure ] rig check, %s: disagreement %.3f mm at the head, %.3f deg\n", k.name,
                  last.displacementMm, last.rotationDeg);
      // The single-camera fits apply the running depth bias, which the fused solve pulls away
      // while the cameras disagree: the disagreement then reads smaller than the bump (0.33 of
      // 0.5 deg here), still far over the limits.
      if (k.w == &bumped) {
        EXPECT_GT(last.rotationDeg, 0.25);
        EXPECT_LT(last.rotationDeg, 0.6);
        EXPECT_GT(last.displacementMm, 2.0);
      }
      if (k.w == &shifted) {
        EXPECT_NEAR(last.displacementMm, 2.0, 0.4);
      }
      if (k.w == &nominal) {
        EXPECT_LT(last.displacementMm, 0.3);
        EXPECT_LT(last.rotationDeg, 0.05);
      }
    }
  }
}

TEST(Tracker, TheRigCheckAllocatesNothing) {
  const World& w = world();
  std::vector<Frame> frames;
  frames.reserve(12);
  for (int k = 0; k < 12; ++k) frames.push_back(w.frame(k));
  TrackerConfig c;
  c.rigCheck.enabled = true;
  c.rigCheck.everyFrames = 1;
  Tracker t(c, w.rig, w.phm, detector());
  ASSERT_TRUE(track(t, 0, frames[0]).valid);
  std::uint64_t allocations = 0;
  double rigMs = 0;
  for (int k = 1; k < 12; ++k) {
    const nasion::test::AllocationScope scope;
    const TrackResult r = track(t, k, frames[static_cast<std::size_t>(k)]);
    allocations += scope.count();
    rigMs += r.times.rigCheckMs;
    EXPECT_TRUE(r.valid) << k << ": " << r.reason;
  }
  EXPECT_GT(rigMs, 0.0) << "the single-camera fits ran";
  EXPECT_EQ(allocations, 0u);
}

// Per-landmark quality: a few landmarks fitted far from the face (a shadow, a strand of hair)
// are dropped and the pose solved from the others, instead of the whole set failing its gate
// (which, while tracking, left the depth term alone).
TEST(Tracker, AFewBadLandmarksDoNotRejectTheOthers) {
  const World& w = world();
  Tracker t({}, w.rig, w.phm, detector());
  const auto spoil = [](Frame& f) {
    for (int c = 0; c < 2; ++c)
      for (const std::size_t i : {19u, 37u, 50u, 64u}) f.landmarks.points[c][i].x += 30.0f;
  };
  Frame f0 = w.frame(0);
  spoil(f0);
  const TrackResult a = track(t, 0, f0);
  ASSERT_TRUE(a.valid) << a.reason;
  EXPECT_EQ(a.quality.landmarks, 2 * 51 - 8);
  EXPECT_TRUE(ct::posesNear(a.ref_T_head, f0.truth, 0.3, 0.1 * M_PI / 180));
  Frame f1 = w.frame(1);
  spoil(f1);
  const TrackResult r = track(t, 1, f1);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.degraded, 0) << "landmark-backed, not the depth-only fallback";
  EXPECT_EQ(r.quality.landmarks, 2 * 51 - 8);
  EXPECT_LT(r.quality.reprojRmsPx, 1.0);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, f1.truth, 0.3, 0.1 * M_PI / 180));
  // Off: the same frame's landmarks fail as a whole and the depth term is used alone.
  TrackerConfig off;
  off.landmarkOutlierPx = 0;
  Tracker u(off, w.rig, w.phm, detector());
  ASSERT_TRUE(track(u, 0, w.frame(0)).valid);
  const TrackResult d = track(u, 1, f1);
  EXPECT_TRUE(d.valid && (d.degraded & kLandmarksUnusable)) << d.reason;
}

// Re-acquisition without detection: after the face was hidden for longer than maxCoastS (no
// prediction any more), the depth term from the last pose seen finds the head, the regions are
// planned around it at full resolution, and the frame acquires from them.
TEST(Tracker, ReacquiresFromDepthWithoutTheDetector) {
  const World& w = world();
  Tracker t({}, w.rig, w.phm, detector());
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(track(t, k, w.frame(k)).valid) << k;
  CameraInput none[2];
  for (int k = 4; k < 25; ++k) EXPECT_FALSE(t.track(kT0 + k * kDt, none, FittedLandmarks{}).valid);
  Se3 p;
  const std::int64_t t25 = kT0 + 25 * kDt;
  ASSERT_FALSE(t.predict(t25, p)) << "hidden for 0.7 s: no prediction";
  Roi rois[2];
  t.planRois(t25, rois);
  EXPECT_TRUE(fullFrame(rois[0], w.rig.color[0])) << "would detect";
  EXPECT_FALSE(t.reacquireFromDepth(t25, none)) << "no depth: nothing to find the head with";
  const Frame f = w.frame(25);
  bool placed = false;
  {
    const nasion::test::AllocationScope scope;
    placed = t.reacquireFromDepth(t25, f.in);
    EXPECT_EQ(scope.count(), 0u);
  }
  ASSERT_TRUE(placed);
  t.planRois(t25, rois);
  for (int c = 0; c < 2; ++c) {
    EXPECT_EQ(rois[c].scale, 1) << c;
    EXPECT_LT(rois[c].width, w.rig.color[c].K.width / 2) << c;
  }
  const TrackResult r = track(t, 25, f);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.outcome, Outcome::Acquired);
  EXPECT_EQ(r.degraded, 0);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, f.truth, 0.3, 0.1 * M_PI / 180));
  // After reset() there is no last pose to start from.
  t.reset();
  EXPECT_FALSE(t.reacquireFromDepth(kT0 + 60 * kDt, w.frame(60).in));
  // Nor beyond reacquireFromDepthS of the last pose seen.
  TrackerConfig shortMemory;
  shortMemory.reacquireFromDepthS = 0.5;
  Tracker u(shortMemory, w.rig, w.phm, detector());
  ASSERT_TRUE(track(u, 0, w.frame(0)).valid);
  const Frame late = w.frame(20);
  EXPECT_FALSE(u.reacquireFromDepth(kT0 + 20 * kDt, late.in));
}

}  // namespace
}  // namespace nasion::track
