// hil: the rig check on a rendered session whose subordinate is bumped mid-session (`nasion synth
// --rig-bump`): through the real playback, pairing, ROI decode and fused tracker, the poses stay
// valid and unflagged before the bump and are flagged CALIBRATION_SUSPECT (and not valid) within
// 5 s after it. The nominal side (no flag over whole sessions) is hil.calibrate's
// tracking with a calibrated rig, and `rig_check_figures` over the benchmark's subjects.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"

namespace nasion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(HilRigCheck, ABumpedSubordinateIsFlaggedWithinFiveSecondsAndNotBefore) {
  auto det = landmarks::Detector::create();
  ASSERT_TRUE(det.ok());
  auto subject = sim::makeSubject(sim::defaultAssets(), 3, **det);
  ASSERT_TRUE(subject.ok());
  constexpr double kBumpS = 2.0;
  sim::SessionOptions so;
  so.outDir = ::testing::TempDir() + "/nasion-hil-rig-bump";
  so.color = core::ColorResolution::R720p;
  so.preset = sim::Preset::Random;
  so.durationS = 6.5;
  so.seed = 21;
  // The cart bumped: the subordinate turned by 0.5 deg on its mount (about its vertical axis).
  so.rigBump = sim::SessionOptions::RigBump{
      kBumpS, core::Se3(core::expSo3(core::Vec3(0, 0.5 * kDeg, 0)), core::Vec3::Zero())};
  ASSERT_TRUE(sim::writeSession(so, *subject).ok());

  firmware::SessionOptions o;
  auto session = firmware::Session::open(so.outDir, o);
  ASSERT_TRUE(session.ok()) << session.error().message;
  auto views = firmware::rigViews(*session);
  ASSERT_TRUE(views.ok()) << views.error().message;
  track::TrackerConfig tc;
  tc.rigCheck.enabled = true;
  firmware::TrackStage stage(tc, *views, *session->phm, **det);
  hal::PairingConfig pc;
  pc.subordinateDelayUs = session->subordinateConfig().subordinateDelayOffMasterUs;
  hal::CapturePairer pairer(pc);
  hal::PooledCapture a, b;
  hal::CapturePair pair;
  bool mEnd = false, sEnd = false;
  std::int64_t t0 = -1;
  int validBefore = 0, framesBefore = 0, flaggedBefore = 0, framesAfter = 0, validFlagged = 0;
  double firstFlagS = -1, lastMm = -1, lastDeg = -1, maxBeforeMm = 0, maxBeforeDeg = 0;
  while (!mEnd || !sEnd) {
    if (!mEnd && !(mEnd = session->recording[0]->next(a) != hal::ReadStatus::Ok))
      pairer.pushMaster(std::move(a));
    if (!sEnd && !(sEnd = session->recording[1]->next(b) != hal::ReadStatus::Ok))
      pairer.pushSubordinate(std::move(b));
    while (pairer.pop(pair)) {
      const std::int64_t t = pair.master.capture.deviceTimestampUs;
      if (t0 < 0) t0 = t;
      const double s = static_cast<double>(t - t0) * 1e-6;
      const auto r = stage.process(&pair.master.capture, &pair.subordinate.capture);
      const bool flagged = (r.degraded & track::kCalibrationSuspect) != 0;
      if (s < kBumpS) {
        ++framesBefore;
        validBefore += r.valid ? 1 : 0;
        flaggedBefore += flagged ? 1 : 0;
        maxBeforeMm = std::max(maxBeforeMm, r.rig.displacementMm);
        maxBeforeDeg = std::max(maxBeforeDeg, r.rig.rotationDeg);
      } else {
        ++framesAfter;
        if (flagged && firstFlagS < 0) firstFlagS = s - kBumpS;
        if (flagged && r.valid) ++validFlagged;
      }
      lastMm = r.rig.displacementMm;
      lastDeg = r.rig.rotationDeg;
    }
  }
  std::printf(
      "[ figure ] rig check, 0.5 deg bump at %.1f s (720p random): before it %d/%d valid, %d "
      "flagged, disagreement at most %.3f mm %.4f deg; flagged %.2f s after it; at the end %.3f "
      "mm %.4f deg\n",
      kBumpS, validBefore, framesBefore, flaggedBefore, maxBeforeMm, maxBeforeDeg, firstFlagS,
      lastMm, lastDeg);
  EXPECT_GE(framesBefore, 55);
  EXPECT_GE(validBefore, framesBefore - 5);
  EXPECT_EQ(flaggedBefore, 0);
  EXPECT_GE(framesAfter, 120);
  ASSERT_GE(firstFlagS, 0) << "the bump was never flagged";
  EXPECT_LE(firstFlagS, 4.5) << "the issue's target: within 5 s";
  EXPECT_EQ(validFlagged, 0) << "a flagged pose is not valid (tracker.rig_check.on_suspect)";
  // The disagreement reads smaller than the bump once the running depth bias has absorbed part
  // of it (1.53 mm, 0.14 deg at the end of a 4.5 s session); it stays over the level that
  // clears the flag (half the limits).
  EXPECT_GT(lastMm, 0.75);
}

}  // namespace
}  // namespace nasion
