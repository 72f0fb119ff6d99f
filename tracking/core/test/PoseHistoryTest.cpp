#include "nasion/tracking/core/PoseHistory.hpp"

#include <gtest/gtest.h>

#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

using test::posesNear;

constexpr std::int64_t kP = 33'333;

// A head turning at 0.3 rad/s about its vertical axis while sliding 30 mm/s along x.
Se3 truth(std::int64_t tUs) {
  const double s = static_cast<double>(tUs) * 1e-6;
  return {expSo3(Vec3(0, 0.3 * s, 0)), Vec3(30.0 * s, 0, 700)};
}

TEST(PoseHistory, InterpolatesBetweenKnownPoses) {
  PoseHistory h(16);
  for (int k = 0; k < 10; ++k) h.add(k * kP, truth(k * kP), true);
  for (std::int64_t t : {kP / 3, 4 * kP + 1234, 8 * kP + kP / 2}) {
    const PoseQuery q = h.at(t, kP);
    ASSERT_EQ(q.kind, PoseQuery::Kind::Interpolated);
    EXPECT_TRUE(posesNear(q.pose, truth(t), 1e-9, 1e-12));  // linear motion: exact
    EXPECT_LE(q.ageUs, 0);
  }
}

TEST(PoseHistory, ExtrapolatesAtMostOneFramePeriodThenIsStale) {
  PoseHistory h(16);
  for (int k = 0; k < 5; ++k) h.add(k * kP, truth(k * kP), true);
  const PoseQuery ok = h.at(4 * kP + kP / 2, kP);
  ASSERT_EQ(ok.kind, PoseQuery::Kind::Extrapolated);
  EXPECT_EQ(ok.ageUs, kP / 2);
  EXPECT_TRUE(posesNear(ok.pose, truth(4 * kP + kP / 2), 1e-9, 1e-12));
  const PoseQuery stale = h.at(4 * kP + kP + 1, kP);
  EXPECT_EQ(stale.kind, PoseQuery::Kind::Stale);
  EXPECT_FALSE(stale.usable());
}

TEST(PoseHistory, NeverBridgesInvalidPoses) {
  PoseHistory h(16);
  h.add(0, truth(0), true);
  h.add(kP, truth(kP), false);  // lost for a frame
  h.add(2 * kP, truth(2 * kP), true);
  EXPECT_EQ(h.at(kP / 2, kP).kind, PoseQuery::Kind::NoPose);
  EXPECT_EQ(h.at(3 * kP / 2, kP).kind, PoseQuery::Kind::NoPose);
  // After the newest valid pose its predecessor is invalid: hold it (no velocity), age counts.
  const PoseQuery q = h.at(2 * kP + 1000, kP);
  EXPECT_EQ(q.kind, PoseQuery::Kind::Extrapolated);
  EXPECT_TRUE(posesNear(q.pose, truth(2 * kP), 0, 0));
  EXPECT_EQ(PoseHistory(4).at(0, kP).kind, PoseQuery::Kind::NoPose);
}

TEST(PoseHistory, NeverInterpolatesAcrossDroppedFrames) {
  PoseHistory h(16);
  h.add(0, truth(0), true);
  h.add(kP, truth(kP), true);
  h.add(5 * kP, truth(5 * kP), true);  // frames 2..4 were dropped
  h.add(6 * kP, truth(6 * kP), true);
  // Within a frame period of the last pose before the gap: extrapolated from it, with its age.
  const PoseQuery near = h.at(kP + kP / 2, kP, 3 * kP / 2);
  EXPECT_EQ(near.kind, PoseQuery::Kind::Extrapolated);
  EXPECT_EQ(near.ageUs, kP / 2);
  // Deep in the gap: not usable, although valid poses bracket it.
  const PoseQuery deep = h.at(3 * kP, kP, 3 * kP / 2);
  EXPECT_EQ(deep.kind, PoseQuery::Kind::Stale);
  EXPECT_FALSE(deep.usable());
  EXPECT_EQ(deep.ageUs, 2 * kP);
  // A normal neighbour pair is still interpolated.
  EXPECT_EQ(h.at(5 * kP + kP / 2, kP, 3 * kP / 2).kind, PoseQuery::Kind::Interpolated);
}

TEST(PoseHistory, ForgetsBeyondItsCapacityAndIgnoresOldTimes) {
  PoseHistory h(4);
  for (int k = 0; k < 10; ++k) h.add(k * kP, truth(k * kP), true);
  EXPECT_EQ(h.size(), 4u);
  EXPECT_EQ(h.at(2 * kP, kP).kind, PoseQuery::Kind::TooOld);
  h.add(3 * kP, truth(0), true);  // older than the newest: ignored
  EXPECT_TRUE(posesNear(h.at(9 * kP, kP).pose, truth(9 * kP), 1e-12, 1e-12));
}

}  // namespace
}  // namespace nasion::core
