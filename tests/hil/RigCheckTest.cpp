// hil: the rig check on rendered sessions whose subordinate is bumped mid-session (`nasion synth
// --rig-bump`): through the real playback, pairing, ROI decode and fused tracker, the poses stay
// valid and unflagged before the bump and are flagged CALIBRATION_SUSPECT (and not valid) within
// 5 s after it, with the exact PHM and with one whose shape is 1.5 mm RMS off the head (the
// stand-in for an enrolled one), on the check's defaults (the depth cameras' agreement, its
// change since the first full window). The single-camera fits against that PHM, judged
// absolutely, flag a sound rig: why the defaults.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "RigCheckRun.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/phm/Perturb.hpp"

namespace nasion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kBumpS = 3.0;

using Figures = test::RigCheckFigures;

landmarks::Detector& detector() {
  static auto det = landmarks::Detector::create();
  return **det;
}

const std::string& bumpedSession() {
  static const std::string dir = [] {
    auto subject = sim::makeSubject(sim::defaultAssets(), 3, detector());
    EXPECT_TRUE(subject.ok());
    sim::SessionOptions so;
    so.outDir = ::testing::TempDir() + "/nasion-hil-rig-bump";
    so.color = core::ColorResolution::R720p;
    so.preset = sim::Preset::Random;
    so.durationS = 7.5;
    so.seed = 21;
    // The cart bumped: the subordinate turned by 0.5 deg on its mount (about its vertical axis).
    so.rigBump = sim::SessionOptions::RigBump{
        kBumpS, core::Se3(core::expSo3(core::Vec3(0, 0.5 * kDeg, 0)), core::Vec3::Zero())};
    EXPECT_TRUE(sim::writeSession(so, *subject).ok());
    return so.outDir;
  }();
  return dir;
}

// The session tracked with `model` (the session's own PHM when null) and the rig check on.
Figures track(const phm::HeadModel* model, const track::RigCheckConfig& check = {}) {
  const Figures f = test::trackRigCheck(bumpedSession(), model, check, kBumpS, detector());
  EXPECT_TRUE(f.ok) << f.error;
  return f;
}

void print(const char* what, const Figures& f) {
  std::printf(
      "[ figure ] rig check, %s, 0.5 deg bump at %.1f s (720p random): before it %d/%d valid, "
      "%d flagged, change at most %.3f mm %.4f deg; flagged %.2f s after it; at the end %.3f mm "
      "%.4f deg\n",
      what, kBumpS, f.validBefore, f.framesBefore, f.flaggedBefore, f.maxBeforeMm, f.maxBeforeDeg,
      f.firstFlagS, f.lastMm, f.lastDeg);
}

void expectFlaggedAfterAndNotBefore(const Figures& f) {
  EXPECT_GE(f.framesBefore, 85);
  EXPECT_GE(f.validBefore, f.framesBefore - 5);
  EXPECT_EQ(f.flaggedBefore, 0);
  EXPECT_GE(f.framesAfter, 120);
  ASSERT_GE(f.firstFlagS, 0) << "the bump was never flagged";
  EXPECT_LE(f.firstFlagS, 4.5) << "the issue's target: within 5 s";
  EXPECT_EQ(f.validFlagged, 0) << "a flagged pose is not valid (tracker.rig_check.on_suspect)";
  // The change reads smaller than the bump once the running depth bias has absorbed part of
  // it; it stays over the level that clears the flag (half the limits).
  EXPECT_GT(f.lastMm, 0.75);
}

TEST(HilRigCheck, ABumpedSubordinateIsFlaggedWithinFiveSecondsAndNotBefore) {
  const Figures f = track(nullptr);
  print("exact PHM, depth agreement since the start (the default)", f);
  expectFlaggedAfterAndNotBefore(f);
}

TEST(HilRigCheck, APhmOffTheHeadMovesTheDepthAgreementNotTheSingleCameraFits) {
  firmware::SessionOptions o;
  auto session = firmware::Session::open(bumpedSession(), o);
  ASSERT_TRUE(session.ok()) << session.error().message;
  const phm::HeadModel perturbed = phm::perturbShape(*session->phm, 1.5, 10);
  const Figures f = track(&perturbed);
  print("PHM 1.5 mm RMS off, depth agreement since the start (the default)", f);
  expectFlaggedAfterAndNotBefore(f);
  // The single-camera fits, judged absolutely, read the PHM's error as a bump.
  track::RigCheckConfig fits;
  fits.statistic = track::RigStatistic::CameraFits;
  fits.sinceStart = false;
  const Figures absolute = track(&perturbed, fits);
  print("PHM 1.5 mm RMS off, single-camera fits, absolute", absolute);
  EXPECT_GT(absolute.flaggedBefore, 0) << "the PHM's error reads as a bump";
}

}  // namespace
}  // namespace nasion
