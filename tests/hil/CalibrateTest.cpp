// hil: a synthetic calibration session (a ChArUco board moved through both Kinects' views, on a
// rig other than the default) -> `calibrateSession` -> rig.json -> tracking a synthetic subject
// with that calibrated rig, through the real playback, decode and fused tracker.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Calibrate.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/sim/session/CalibrationSession.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"

namespace nasion {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Tracks every pair of a session with the rig at rigPath; RMSD (mm, deg) of the valid poses, the
// poses the rig check flagged and its largest disagreement (mm at the head, deg).
struct RigCheckSeen {
  std::size_t flagged = 0;
  double maxMm = 0, maxDeg = 0;
};
void trackWith(const std::string& dir, const std::string& rigPath, std::size_t& valid,
               std::size_t& pairs, double& tMm, double& rDeg, RigCheckSeen& rig) {
  firmware::SessionOptions so;
  so.rigPath = rigPath;
  so.truth = firmware::Load::Required;
  auto session = firmware::Session::open(dir, so);
  ASSERT_TRUE(session.ok()) << session.error().message;
  std::map<std::int64_t, core::Se3> truth;
  for (const eval::Sample& t : *session->truth) truth[t.tUs] = t.pose;
  static auto det = landmarks::Detector::create();
  ASSERT_TRUE(det.ok());
  auto views = firmware::rigViews(*session);
  ASSERT_TRUE(views.ok()) << views.error().message;
  track::TrackerConfig tc;
  tc.rigCheck.enabled = true;
  firmware::TrackStage stage(tc, *views, *session->phm, **det);
  hal::PairingConfig pc;
  pc.subordinateDelayUs = session->subordinateConfig().subordinateDelayOffMasterUs;
  hal::SourcePairer pairer(*session->recording[0], *session->recording[1], pc);
  hal::CapturePair pair;
  double se = 0, sr = 0;
  valid = pairs = 0;
  while (pairer.next(pair)) {
    const auto r = stage.process(&pair.master.capture, &pair.subordinate.capture);
    ++pairs;
    if (r.degraded & track::kCalibrationSuspect) ++rig.flagged;
    rig.maxMm = std::max(rig.maxMm, r.rig.displacementMm);
    rig.maxDeg = std::max(rig.maxDeg, r.rig.rotationDeg);
    if (!r.valid) continue;
    ++valid;
    const core::Se3& g = truth.at(pair.master.capture.deviceTimestampUs);
    se += (r.ref_T_head.translation() - g.translation()).squaredNorm();
    sr += std::pow(core::logSo3(r.ref_T_head.rotation() * g.rotation().conjugate()).norm(), 2);
  }
  tMm = std::sqrt(se / static_cast<double>(std::max<std::size_t>(valid, 1)));
  rDeg = std::sqrt(sr / static_cast<double>(std::max<std::size_t>(valid, 1))) / kDeg;
}

TEST(HilCalibrate, CalibrationSessionToRigJsonToTracking) {
  // A rig other than the default: 340 mm baseline, turned in by 1.5 deg.
  const core::Se3 truthRig(core::expSo3(core::Vec3(0.5, -1.5, 0.8) * kDeg),
                           core::Vec3(340.0, 4.0, -3.0));
  sim::CalibrationSessionOptions co;
  co.session.outDir = ::testing::TempDir() + "/nasion-hil-calibration";
  co.session.color = core::ColorResolution::R720p;
  co.session.durationS = 8.0;
  co.session.seed = 5;
  co.session.ref_T_sub = truthRig;
  co.board = calib::parseBoardSpec(calib::kDefaultBoard).value();
  ASSERT_TRUE(sim::writeCalibrationSession(co).ok());

  firmware::CalibrateSessionOptions o;
  o.every = 4;
  auto c = firmware::calibrateSession(co.session.outDir, co.board, o);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_TRUE(c->ok()) << c->refusal;
  const calib::RigCalibResult& r = c->result;
  const double dt = (r.ref_T_sub.translation() - truthRig.translation()).norm();
  const double dr =
      core::logSo3(r.ref_T_sub.rotation() * truthRig.rotation().conjugate()).norm() / kDeg;
  std::printf(
      "[ figure ] calibration session (720p, 8 s, every 4th pair): %d of %d views used, RMS %.3f "
      "px, ref_T_sub error %.3f mm, %.4f deg; sigma %.3f %.3f %.3f mm\n",
      r.viewsUsed, c->examined, r.rmsPx, dt, dr, r.sigma[0], r.sigma[1], r.sigma[2]);
  EXPECT_LT(dt, 0.3);
  EXPECT_LT(dr, 0.03);
  EXPECT_LE(r.rmsPx, 0.3);
  EXPECT_GE(r.viewsUsed, 30);
  // The board's size in SPEC against the depth cameras: right here; 5 % too large refused.
  std::printf("[ figure ] board scale against the depth cameras: ratio %.4f over %d views (%s)\n",
              c->scale.ratio, c->scale.views, c->scale.message.c_str());
  EXPECT_GE(c->scale.views, 30);
  EXPECT_FALSE(c->scale.warn || c->scale.refuse) << c->scale.message;
  EXPECT_NEAR(c->scale.ratio, 1.0, 0.01);
  {
    calib::BoardSpec wrong = co.board;
    wrong.squareMm = 42.0;
    wrong.markerMm = 31.5;
    firmware::CalibrateSessionOptions wo;
    wo.every = 8;
    auto w = firmware::calibrateSession(co.session.outDir, wrong, wo);
    ASSERT_TRUE(w.ok()) << w.error().message;
    std::printf("[ figure ] a 42 mm SPEC for the 40 mm board: ratio %.4f, %s\n", w->scale.ratio,
                w->refusal.c_str());
    EXPECT_FALSE(w->ok()) << "a wrong square size is refused";
    EXPECT_NE(w->refusal.find("WrongBoardScale"), std::string::npos) << w->refusal;
    EXPECT_NEAR(w->scale.measuredSquareMm, 40.0, 0.4);
  }
  const std::string report = firmware::calibrationReport(*c, co.board, co.session.outDir);
  EXPECT_NE(report.find("\"views_used\""), std::string::npos);
  // The serials come from the recordings.
  auto truthJson = core::loadRig(co.session.outDir + "/rig.json");
  ASSERT_TRUE(truthJson.ok());
  EXPECT_EQ(c->rig.master.serial, truthJson->master.serial);
  EXPECT_EQ(c->rig.subordinate.serial, truthJson->subordinate.serial);
  const std::string calibrated = ::testing::TempDir() + "/nasion-hil-calibrated-rig.json";
  ASSERT_TRUE(firmware::writeFileAtomically(calibrated, core::serializeRig(c->rig)).ok());

  // Tracking on the same rig, with the calibrated rig.json instead of the true one.
  auto det = landmarks::Detector::create();
  ASSERT_TRUE(det.ok());
  auto subject = sim::makeSubject(sim::defaultAssets(), 2, **det);
  ASSERT_TRUE(subject.ok());
  sim::SessionOptions so;
  so.outDir = ::testing::TempDir() + "/nasion-hil-calibrated-tracking";
  so.color = core::ColorResolution::R720p;
  so.preset = sim::Preset::Random;
  so.durationS = 3.0;
  so.seed = 11;
  so.ref_T_sub = truthRig;
  ASSERT_TRUE(sim::writeSession(so, *subject).ok());
  ASSERT_TRUE(phm::savePhm(subject->model, so.outDir + "/subject.phm").ok());
  std::size_t valid = 0, pairs = 0, validTrue = 0, pairsTrue = 0;
  double tMm = 0, rDeg = 0, tTrue = 0, rTrue = 0;
  RigCheckSeen rig, rigTrue;
  trackWith(so.outDir, calibrated, valid, pairs, tMm, rDeg, rig);
  trackWith(so.outDir, "", validTrue, pairsTrue, tTrue, rTrue, rigTrue);
  std::printf(
      "[ figure ] rig check with the calibrated rig: %zu flagged, disagreement at most %.3f mm "
      "%.4f deg; with the true rig: %zu flagged, %.3f mm %.4f deg\n",
      rig.flagged, rig.maxMm, rig.maxDeg, rigTrue.flagged, rigTrue.maxMm, rigTrue.maxDeg);
  EXPECT_EQ(rig.flagged, 0u) << "a calibrated rig is not suspect";
  EXPECT_EQ(rigTrue.flagged, 0u);
  std::printf(
      "[ figure ] tracking (720p random, 3 s) with the calibrated rig: %zu/%zu valid, RMSD %.3f "
      "mm %.3f deg; with the true rig: %zu/%zu valid, %.3f mm %.3f deg\n",
      valid, pairs, tMm, rDeg, validTrue, pairsTrue, tTrue, rTrue);
  EXPECT_GE(pairs, 85u);
  EXPECT_EQ(valid, validTrue);
  EXPECT_LT(tMm, 1.5);
  EXPECT_LT(rDeg, 0.6);
  EXPECT_LT(std::abs(tMm - tTrue), 0.1);
  EXPECT_LT(std::abs(rDeg - rTrue), 0.05);
}

}  // namespace
}  // namespace nasion
