#include <gtest/gtest.h>

#include <cmath>

#include "nasion/sim/scene/Motion.hpp"
#include "nasion/sim/scene/Rig.hpp"

namespace nasion::sim {
namespace {

TEST(Motion, ProtocolReachesTheStudysAmplitudesSmoothly) {
  const Trajectory t = Trajectory::make(Preset::Protocol, 1);
  double maxYaw = 0, maxPitch = 0, maxRoll = 0, maxT = 0, maxStepDeg = 0;
  HeadMotion prev = t.at(0);
  EXPECT_EQ(prev.yawRad, 0);
  for (double s = 0; s < t.naturalDurationS(); s += 1.0 / 30) {
    const HeadMotion m = t.at(s);
    maxYaw = std::max(maxYaw, std::abs(m.yawRad));
    maxPitch = std::max(maxPitch, std::abs(m.pitchRad));
    maxRoll = std::max(maxRoll, std::abs(m.rollRad));
    maxT = std::max(maxT, m.translationMm.cwiseAbs().maxCoeff());
    maxStepDeg = std::max(maxStepDeg, std::abs(m.yawRad - prev.yawRad) * 180 / M_PI);
    prev = m;
  }
  EXPECT_NEAR(maxYaw * 180 / M_PI, 40, 0.5);
  EXPECT_NEAR(maxPitch * 180 / M_PI, 25, 0.5);
  EXPECT_NEAR(maxRoll * 180 / M_PI, 25, 0.5);
  EXPECT_NEAR(maxT, 80, 0.5);
  EXPECT_LT(maxStepDeg,
            3.5);  // per frame at 30 fps: at most ~105 deg/s, a brisk but ordinary head turn
  EXPECT_STREQ(t.segmentAt(0.5), "still");
  EXPECT_STREQ(t.segmentAt(2.0), "sway");
}

TEST(Motion, RandomIsSeededAndStillIsStill) {
  const Trajectory a = Trajectory::make(Preset::Random, 5), b = Trajectory::make(Preset::Random, 5),
                   c = Trajectory::make(Preset::Random, 6);
  EXPECT_EQ(a.at(7.3).yawRad, b.at(7.3).yawRad);
  EXPECT_NE(a.at(7.3).yawRad, c.at(7.3).yawRad);
  const Trajectory s = Trajectory::make(Preset::Still, 1);
  EXPECT_EQ(s.at(3.0).translationMm.norm(), 0.0);
  EXPECT_FALSE(parsePreset("walk").ok());
  EXPECT_NE(parsePreset("walk").error().message.find("--preset"), std::string::npos);
}

TEST(Motion, RotationIsAboutTheNeckPivot) {
  const core::Se3 n = neutralPose(700);
  HeadMotion m;
  m.yawRad = 0.5;
  const core::Se3 h = applyMotion(n, m);
  // The pivot stays put; the nasion (origin of S_head) moves.
  EXPECT_LT((h * kNeckPivotMm - n * kNeckPivotMm).norm(), 1e-9);
  EXPECT_GT((h.translation() - n.translation()).norm(), 30.0);
}

TEST(Rig, IsTheStudysAndTimingFollowsTheSdk) {
  auto rig = makeRig();
  ASSERT_TRUE(rig.ok());
  EXPECT_NEAR(rig->calibration.ref_T_sub.translation().x(), 355.0, 1e-9);
  EXPECT_LT(std::abs(rig->calibration.ref_T_sub.translation().y()), 2.0);
  // Master/subordinate depth captures at least 160 us apart (SDK recommendation).
  EXPECT_GE(kSubordinateDelayUs, 160);
  EXPECT_EQ(frameTimestampUs(30) - frameTimestampUs(0), 1'000'000);
  EXPECT_NE(rig->serial[0], rig->serial[1]);
}

}  // namespace
}  // namespace nasion::sim
