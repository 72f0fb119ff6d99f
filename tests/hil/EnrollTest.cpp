// hil: a synthetic face scan (720p, the facescan preset's look-straight and turn) ->
// `enrollSession`
// -> the enrolled PHM against the true one -> a separate session of the same subject tracked
// (fused) with the enrolled PHM through the real playback, decode and tracker: the TMS target
// error. And a scan in which the subject does not turn, refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Enroll.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/enroll/ModelError.hpp"
#include "nasion/tracking/enroll/TmsTargets.hpp"

namespace nasion {
namespace {

// Every pair of a session tracked with `model`: the poses as samples.
std::vector<eval::Sample> trackWith(const std::string& dir, const phm::HeadModel& model,
                                    landmarks::Detector& det, std::vector<eval::Sample>& truth) {
  firmware::SessionOptions so;
  so.phm = firmware::Load::Skip;
  so.truth = firmware::Load::Required;
  auto session = firmware::Session::open(dir, so);
  EXPECT_TRUE(session.ok()) << session.error().message;
  if (!session.ok()) return {};
  truth = *session->truth;
  auto views = firmware::rigViews(*session);
  EXPECT_TRUE(views.ok());
  if (!views.ok()) return {};
  firmware::TrackStage stage(track::TrackerConfig{}, *views, model, det);
  hal::PairingConfig pc;
  pc.subordinateDelayUs = session->subordinateConfig().subordinateDelayOffMasterUs;
  hal::CapturePairer pairer(pc);
  hal::PooledCapture a, b;
  hal::CapturePair pair;
  bool mEnd = false, sEnd = false;
  std::vector<eval::Sample> out;
  while (!mEnd || !sEnd) {
    if (!mEnd && !(mEnd = session->recording[0]->next(a) != hal::ReadStatus::Ok))
      pairer.pushMaster(std::move(a));
    if (!sEnd && !(sEnd = session->recording[1]->next(b) != hal::ReadStatus::Ok))
      pairer.pushSubordinate(std::move(b));
    while (pairer.pop(pair)) {
      const auto r = stage.process(&pair.master.capture, &pair.subordinate.capture);
      out.push_back({pair.master.capture.deviceTimestampUs, r.valid, r.ref_T_head, {}});
    }
  }
  return out;
}

TEST(HilEnroll, FaceScanToEnrolledModelToTracking) {
  auto det = landmarks::Detector::create();  // as sim makes its subjects (HOG on the photographs)
  ASSERT_TRUE(det.ok());
  constexpr int kSubject = 3;
  auto subject = sim::makeSubject(sim::defaultAssets(), kSubject, **det);
  ASSERT_TRUE(subject.ok()) << subject.error().message;
  const std::string root = ::testing::TempDir() + "/nasion-hil-enroll";
  // The scan: look straight 2 s, turn about 40 deg each way (the first 12 s of the protocol).
  sim::SessionOptions scan;
  scan.outDir = root + "/facescan";
  scan.preset = sim::Preset::Facescan;
  scan.color = core::ColorResolution::R720p;
  scan.durationS = 12.0;
  scan.subject = kSubject;
  scan.seed = 31;
  ASSERT_TRUE(sim::writeSession(scan, *subject).ok());

  firmware::EnrollSessionOptions eo;
  eo.priorDir = std::string(NASION_ASSETS_DIR) + "/makehuman-head";
  eo.every = 3;
  auto enrolled = firmware::enrollSession(scan.outDir, eo);
  ASSERT_TRUE(enrolled.ok()) << enrolled.error().message;
  std::printf("[ figure ] %s", firmware::enrollSummary(*enrolled).c_str());
  const phm::HeadModel& model = enrolled->result.model;
  ASSERT_TRUE(phm::validatePhm(model, "enrolled").ok());
  auto err = enroll::modelError(model, subject->model);
  ASSERT_TRUE(err.ok()) << err.error().message;
  std::printf(
      "[ figure ] enrolled vs true PHM: face RMS %.3f mm, landmarks median %.2f mm, 10-20 median "
      "%.1f max %.1f mm (F3 %.1f, F4 %.1f)\n",
      err->faceRmsMm, err->landmarks.medianMm, err->tenTwenty.medianMm, err->tenTwenty.maxMm,
      err->f3Mm, err->f4Mm);
  {
    // Where the model's error comes from: the template (the measurement) against the true head,
    // placed as the model is registered, then by its own point-to-plane ICP.
    const enroll::Surface truthSurface = enroll::surfaceOf(subject->model);
    std::vector<core::Vec3> tpl;
    for (const auto& v : enrolled->result.scan.vertices) tpl.push_back(v.cast<double>());
    const auto rms = [&](const core::Se3& head_T_model, std::size_t& near) {
      double sse = 0;
      near = 0;
      for (const auto& p : tpl) {
        core::Vec3 q, n;
        const core::Vec3 x = head_T_model * p;
        if (!truthSurface.closest(x, 20.0, q, n)) continue;
        sse += (q - x).squaredNorm();
        ++near;
      }
      return near ? std::sqrt(sse / static_cast<double>(near)) : -1.0;
    };
    std::size_t n0 = 0, n1 = 0;
    const double placed = rms(err->registration.head_T_model, n0);
    const auto icp = enroll::icpPointToPlane(tpl, truthSurface, err->registration.head_T_model);
    const double own = rms(icp.target_T_source, n1);
    // The true face's vertices to the model, split by whether the template covers them.
    {
      const enroll::Surface tplSurface(enrolled->result.scan.vertices,
                                       enrolled->result.scan.triangles);
      const enroll::Surface modelSurface = enroll::surfaceOf(model);
      const core::Se3 model_T_head = err->registration.head_T_model.inverse();
      double sIn = 0, sOut = 0;
      std::size_t nIn = 0, nOut = 0;
      const auto& tv = subject->model.vertices;
      for (std::size_t i = 0; i < tv.size(); ++i) {
        if (i >= subject->model.faceMask.size() || !subject->model.faceMask[i]) continue;
        const core::Vec3 p = model_T_head * tv[i].cast<double>();
        core::Vec3 q, n;
        if (!modelSurface.closest(p, 20.0, q, n)) continue;
        core::Vec3 q2, n2;
        if (tplSurface.closest(p, 3.0, q2, n2)) {
          sIn += (q - p).squaredNorm();
          ++nIn;
        } else {
          sOut += (q - p).squaredNorm();
          ++nOut;
        }
      }
      std::printf(
          "[ figure ] the true face to the model: RMS %.2f mm where the template covers it (%zu "
          "vertices), %.2f mm elsewhere (%zu)\n",
          nIn ? std::sqrt(sIn / static_cast<double>(nIn)) : -1.0, nIn,
          nOut ? std::sqrt(sOut / static_cast<double>(nOut)) : -1.0, nOut);
    }
    std::printf(
        "[ figure ] the template against the true head: RMS %.2f mm placed as the model is "
        "registered (%zu of %zu points within 20 mm), %.2f mm after its own ICP (%zu)\n",
        placed, n0, tpl.size(), own, n1);
  }
  // The model against the truth is printed, not asserted: the targets (face RMS <= 0.8
  // mm, landmarks median <= 2) are not met yet (tracking/enroll/README.md, Limits).
  EXPECT_GT(enrolled->result.report.framesUsed, 60u);

  // A separate session of the same subject (random motion), tracked with the enrolled PHM.
  sim::SessionOptions track;
  track.outDir = root + "/random";
  track.preset = sim::Preset::Random;
  track.color = core::ColorResolution::R720p;
  track.durationS = 5.0;
  track.subject = kSubject;
  track.seed = 32;
  ASSERT_TRUE(sim::writeSession(track, *subject).ok());
  std::vector<eval::Sample> truth;
  const auto est = trackWith(track.outDir, model, **det, truth);
  auto targets = enroll::tmsTargets(subject->model);
  ASSERT_TRUE(targets.ok());
  const eval::TargetReport te =
      eval::targetError(est, truth, err->registration.head_T_model, *targets);
  std::size_t valid = 0;
  for (const auto& s : est) valid += s.valid ? 1 : 0;
  std::printf(
      "[ figure ] tracked with the enrolled PHM (720p random, 5 s): %zu/%zu valid, target error "
      "median %.2f mm, p95 %.2f, max %.2f, %zu frames > 5 mm\n",
      valid, est.size(), te.all.medianMm, te.all.p95Mm, te.all.maxMm, te.framesOver5Mm);
  EXPECT_GE(valid + 3, est.size());
  EXPECT_LT(te.all.medianMm, 1.5);
  EXPECT_LT(te.all.p95Mm, 3.0);
  EXPECT_EQ(te.framesOver5Mm, 0u);
}

TEST(HilEnroll, AScanWithoutTurningIsRefused) {
  auto det = landmarks::Detector::create();
  ASSERT_TRUE(det.ok());
  auto subject = sim::makeSubject(sim::defaultAssets(), 1, **det);
  ASSERT_TRUE(subject.ok());
  sim::SessionOptions still;
  still.outDir = ::testing::TempDir() + "/nasion-hil-enroll/still";
  still.preset = sim::Preset::Still;
  still.color = core::ColorResolution::R720p;
  still.durationS = 3.0;
  still.subject = 1;
  still.seed = 33;
  ASSERT_TRUE(sim::writeSession(still, *subject).ok());
  firmware::EnrollSessionOptions eo;
  eo.priorDir = std::string(NASION_ASSETS_DIR) + "/makehuman-head";
  auto r = firmware::enrollSession(still.outDir, eo);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("turn"), std::string::npos) << r.error().message;
  std::printf("[ figure ] refused: %s\n", r.error().message.c_str());
}

}  // namespace
}  // namespace nasion
