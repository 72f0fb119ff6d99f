#include "nasion/firmware/RunStats.hpp"

#include <gtest/gtest.h>

namespace nasion::firmware {
namespace {

TEST(RunStats, PercentilesOfWhatWasRecorded) {
  RunStats s;
  for (int i = 0; i < 100; ++i) {
    s.recordStages(static_cast<std::uint64_t>(i), i, 2.0 * i, 3.0 * i);
    s.recordPublished(static_cast<float>(100 - i), {i * 33'333, i % 10 != 0, core::Se3(), {}});
  }
  EXPECT_EQ(s.poses(), 100u);
  EXPECT_EQ(s.valid(), 90u);
  EXPECT_DOUBLE_EQ(s.stage(0).p50Ms, 50.0);
  EXPECT_DOUBLE_EQ(s.stage(1).p99Ms, 198.0);
  const LatencySummary l = s.latency();
  EXPECT_DOUBLE_EQ(l.p50Ms, 51.0);
  EXPECT_DOUBLE_EQ(l.p99Ms, 100.0);
  EXPECT_DOUBLE_EQ(l.maxMs, 100.0);
}

TEST(RunStats, NothingRecordedGivesZeros) {
  RunStats s;
  EXPECT_EQ(s.latency().maxMs, 0.0);
  EXPECT_EQ(s.stage(2).p99Ms, 0.0);
}

TEST(RunStats, ComparesThePublishedPosesWithTheTruthInTimeOrder) {
  RunStats s;
  std::vector<eval::Sample> truth;
  for (int i = 0; i < 30; ++i) {
    const core::Se3 pose(core::Mat3::Identity(), core::Vec3(i, 0, 500));
    truth.push_back({i * 33'333, true, pose, {}});
  }
  // Published out of order and 1 mm off along x.
  for (int i = 29; i >= 0; --i) {
    const core::Se3 pose(core::Mat3::Identity(), core::Vec3(i + 1.0, 0, 500));
    s.recordPublished(1.0f, {i * 33'333, true, pose, {}});
  }
  const eval::Report r = s.compare(truth);
  EXPECT_NEAR(r.overall.translationRmsdMm, 1.0, 1e-9);
  EXPECT_NEAR(r.overall.failureRatePct, 0.0, 1e-9);
}

}  // namespace
}  // namespace nasion::firmware
