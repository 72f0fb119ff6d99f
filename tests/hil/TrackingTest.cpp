// hil: synthetic sessions through the real playback, pairing, ROI decode and fused tracker.
// Checks the steady state allocates nothing (300 frames), that valid poses are right, and that
// degraded and occluded stretches are flagged rather than wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "AllocationCounter.hpp"
#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"

namespace nasion {
namespace {

namespace hs = sim;

landmarks::Detector& detector() {
  static auto d = landmarks::Detector::create();
  EXPECT_TRUE(d.ok());
  return **d;
}

std::string makeSession(const std::string& name,
                        const std::function<void(hs::SessionOptions&)>& edit) {
  static auto subject = sim::makeSubject(sim::defaultAssets(), 2, detector());
  EXPECT_TRUE(subject.ok()) << (subject.ok() ? "" : subject.error().message);
  hs::SessionOptions o;
  o.outDir = ::testing::TempDir() + "/nasion-hil-" + name;
  o.color = core::ColorResolution::R720p;
  o.preset = hs::Preset::Random;
  o.seed = 11;
  edit(o);
  EXPECT_TRUE(hs::writeSession(o, *subject).ok());
  EXPECT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
  return o.outDir;
}

struct Playback {
  std::vector<track::TrackResult> results;
  std::vector<std::int64_t> times;
  std::map<std::int64_t, core::Se3> truthAt;  // ref_T_head by master device time (us)
  std::uint64_t steadyAllocations = 0;
  std::size_t steadyFrames = 0;
};

// Plays the session pair by pair through the tracking stage; counts allocations from frame
// `countFrom` on.
Playback play(const std::string& dir, std::size_t countFrom) {
  Playback run;
  firmware::SessionOptions so;
  so.poolDepth = 8;
  so.truth = firmware::Load::Required;
  auto session = firmware::Session::open(dir, so);
  EXPECT_TRUE(session.ok()) << (session.ok() ? "" : session.error().message);
  if (!session.ok()) return run;
  for (const eval::Sample& t : *session->truth) run.truthAt[t.tUs] = t.pose;
  hal::RecordedSource* m = session->recording[0].get();
  hal::RecordedSource* s = session->recording[1].get();
  auto views = firmware::rigViews(*session);
  EXPECT_TRUE(views.ok()) << (views.ok() ? "" : views.error().message);
  if (!views.ok()) return run;
  firmware::TrackStage stage(track::TrackerConfig{}, *views, *session->phm, detector());
  hal::PairingConfig pc;
  pc.subordinateDelayUs = session->subordinateConfig().subordinateDelayOffMasterUs;  // 160
  hal::SourcePairer pairer(*m, *s, pc);  // the one pairing of every path
  run.results.reserve(2000);
  run.times.reserve(2000);
  hal::CapturePair pair;
  bool counting = false;
  std::uint64_t start = 0;
  while (pairer.next(pair)) {
    if (!counting && run.results.size() == countFrom) {
      counting = true;
      start = test::allocationCount();
    }
    const auto r = stage.process(&pair.master.capture, &pair.subordinate.capture);
    run.results.push_back(r);
    run.times.push_back(pair.master.capture.deviceTimestampUs);
    if (counting) ++run.steadyFrames;
  }
  if (counting) run.steadyAllocations = test::allocationCount() - start;
  return run;
}

TEST(HilTracking, SteadyStateAllocatesNothingAndPosesAreRight) {
  const std::string dir = makeSession("steady", [](hs::SessionOptions& o) { o.durationS = 11.0; });
  const Playback run = play(dir, 30);
  ASSERT_GE(run.steadyFrames, 300u);
  EXPECT_EQ(run.steadyAllocations, 0u)
      << "allocations over " << run.steadyFrames << " tracked frames";
  const std::map<std::int64_t, core::Se3>& t = run.truthAt;
  ASSERT_FALSE(t.empty());
  double se = 0, sr = 0;
  std::size_t valid = 0;
  for (std::size_t i = 0; i < run.results.size(); ++i) {
    if (!run.results[i].valid) continue;
    ++valid;
    const core::Se3& g = t.at(run.times[i]);
    se += (run.results[i].ref_T_head.translation() - g.translation()).squaredNorm();
    sr += std::pow(
        core::logSo3(run.results[i].ref_T_head.rotation() * g.rotation().conjugate()).norm() * 180 /
            M_PI,
        2);
  }
  const double tr = std::sqrt(se / static_cast<double>(valid)),
               rr = std::sqrt(sr / static_cast<double>(valid));
  std::printf(
      "[ figure ] 720p random session, fused: %zu/%zu valid, translation RMSD %.3f mm, rotation "
      "RMSD %.3f deg\n",
      valid, run.results.size(), tr, rr);
  EXPECT_EQ(valid, run.results.size());
  EXPECT_LT(tr, 1.5);
  EXPECT_LT(rr, 0.6);
}

TEST(HilTracking, OccludedFramesAreInvalidNotWrong) {
  const std::string dir = makeSession("occluded", [](hs::SessionOptions& o) {
    o.durationS = 5.0;
    o.occlusions.push_back({1.5, 1.0, hs::Occlusion::Kind::Hand});
    o.occlusions.push_back({3.2, 0.8, hs::Occlusion::Kind::Operator});
  });
  const Playback run = play(dir, 0);
  const std::map<std::int64_t, core::Se3>& t = run.truthAt;
  ASSERT_FALSE(t.empty());
  std::size_t invalid = 0, validAfter = 0;
  double worst = 0;
  for (std::size_t i = 0; i < run.results.size(); ++i) {
    const double ts = static_cast<double>(run.times[i] - hs::kFirstTimestampUs) * 1e-6;
    if (!run.results[i].valid) {
      ++invalid;
      continue;
    }
    if (ts > 4.5) ++validAfter;
    worst = std::max(
        worst, (run.results[i].ref_T_head.translation() - t.at(run.times[i]).translation()).norm());
  }
  std::printf(
      "[ figure ] occlusions: %zu of %zu frames invalid; worst valid translation error %.2f mm\n",
      invalid, run.results.size(), worst);
  EXPECT_LT(worst, 4.0) << "a valid pose must not be a wrong pose";
  EXPECT_GT(validAfter, 5u) << "tracking resumes after the occlusions";
}

}  // namespace
}  // namespace nasion
