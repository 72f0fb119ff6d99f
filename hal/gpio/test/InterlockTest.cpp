#include "nasion/hal/gpio/Interlock.hpp"

#include <gtest/gtest.h>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::hal::gpio {
namespace {

using core::Se3;
using core::Vec3;

constexpr std::int64_t kPeriod = 33'333'333;

Se3 head(double xMm, double yawDeg = 0) {
  return {core::expSo3(Vec3(0, yawDeg * M_PI / 180.0, 0)), Vec3(xMm, 0, 700)};
}

InterlockConfig config() {
  InterlockConfig c;
  c.targetInHeadMm = Vec3(0, 0, 90);  // a scalp point 9 cm from the nasion
  c.maxPoseAgeNs = kPeriod;
  return c;
}

TEST(Interlock, HighOnlyWithAValidFreshPoseAndATargetCheck) {
  Interlock il(config());
  EXPECT_EQ(il.reason(0), InterlockReason::PoseInvalid);  // fails low from the start
  EXPECT_FALSE(il.targetCheck()) << "no valid pose to confirm against";
  il.onPose(1'000'000'000, head(0), true);
  EXPECT_EQ(il.reason(1'000'000'000), InterlockReason::NoTargetCheck)
      << "the early one did not take";
  EXPECT_TRUE(il.targetCheck());
  EXPECT_TRUE(il.allowed(1'000'000'000));
  il.onPose(1'000'000'000 + kPeriod, head(0.5), true);
  EXPECT_TRUE(il.allowed(1'000'000'000 + kPeriod));
  il.onPose(1'000'000'000 + 2 * kPeriod, head(0.5), false);  // tracking lost
  EXPECT_EQ(il.reason(1'000'000'000 + 2 * kPeriod), InterlockReason::PoseInvalid);
}

TEST(Interlock, LowWithinOneFramePeriodWhenPosesStop) {
  Interlock il(config());
  const std::int64_t t = 5'000'000'000;
  il.onPose(t, head(0), true);
  il.targetCheck();
  EXPECT_TRUE(il.allowed(t + kPeriod));       // still within one frame period
  EXPECT_FALSE(il.allowed(t + kPeriod + 1));  // a stalled tracker: low
  EXPECT_EQ(il.reason(t + kPeriod + 1), InterlockReason::PoseStale);
}

// A camera lost: low at once, though the last pose is fresh; high again only with a pose captured
// after the loss (one captured before it and delivered late does not count).
TEST(Interlock, ACameraLostDropsTheLineAtOnceUntilAPoseFromAfterItsReturn) {
  Interlock il(config());
  const std::int64_t t = 5'000'000'000;
  il.onPose(t, head(0), true);
  il.targetCheck();
  ASSERT_TRUE(il.allowed(t + 1'000'000));
  il.cameraLost(t + 2'000'000);
  EXPECT_EQ(il.reason(t + 2'000'000), InterlockReason::CameraLost);
  il.onPose(t + 1'500'000, head(0), true);  // captured before the loss
  EXPECT_EQ(il.reason(t + 3'000'000), InterlockReason::CameraLost);
  il.onPose(t + 900'000'000, head(0.2), true);  // after the camera's return
  EXPECT_TRUE(il.allowed(t + 900'000'000));
  EXPECT_STREQ(toString(InterlockReason::CameraLost), "a camera is lost");
}

TEST(Interlock, APoseIsJudgedByItsCaptureTimeNotItsArrival) {
  Interlock il(config());
  const std::int64_t t = 5'000'000'000;
  il.onPose(t, head(0), true);
  il.targetCheck();
  ASSERT_TRUE(il.allowed(t + 1'000'000));
  // The next pose was captured on time but reaches the interlock 200 ms late (a tracker or a
  // queue that fell behind): it is already too old to hold the line high.
  il.onPose(t + kPeriod, head(0), true);
  EXPECT_EQ(il.reason(t + kPeriod + 200'000'000), InterlockReason::PoseStale);
  // A pose older than the newest one (out of order) refreshes nothing.
  il.onPose(t + kPeriod / 2, head(0), true);
  EXPECT_EQ(il.reason(t + kPeriod + 200'000'000), InterlockReason::PoseStale);
  // Nor can it hide that the newest pose was invalid.
  il.onPose(t + 2 * kPeriod, head(0), false);
  il.onPose(t + kPeriod + 1, head(0), true);
  EXPECT_EQ(il.reason(t + 2 * kPeriod + 1), InterlockReason::PoseInvalid);
}

TEST(Interlock, LowWhenTheHeadMovesPastTheThreshold) {
  Interlock il(config());
  il.onPose(0, head(0), true);
  il.targetCheck();
  il.onPose(kPeriod, head(2.9), true);
  EXPECT_TRUE(il.allowed(kPeriod));
  il.onPose(2 * kPeriod, head(3.1), true);  // 3.1 mm at the target
  EXPECT_EQ(il.reason(2 * kPeriod), InterlockReason::Moved);
  EXPECT_NEAR(il.motionMm(), 3.1, 1e-9);
  il.targetCheck();  // the operator re-checks the target
  EXPECT_TRUE(il.allowed(2 * kPeriod));
  il.onPose(3 * kPeriod, head(3.1, 2.5), true);  // 2.5 degrees of yaw
  EXPECT_EQ(il.reason(3 * kPeriod), InterlockReason::Moved);
  // Back where it was checked: still low; the check was spent when the head moved away.
  il.onPose(4 * kPeriod, head(3.1), true);
  EXPECT_EQ(il.reason(4 * kPeriod), InterlockReason::Moved);
  il.targetCheck();
  EXPECT_TRUE(il.allowed(4 * kPeriod));
}

TEST(Interlock, FaultsLatchLowAndAFailedWriteIsAFault) {
  Interlock il(config());
  il.onPose(0, head(0), true);
  il.targetCheck();
  SimOutput line;
  ASSERT_TRUE(il.apply(line, 0));
  EXPECT_TRUE(line.level());
  il.fault();
  ASSERT_TRUE(il.apply(line, 1));
  EXPECT_FALSE(line.level());
  il.onPose(2, head(0), true);
  EXPECT_EQ(il.reason(2), InterlockReason::Fault);  // latched
  il.clearFault();
  EXPECT_TRUE(il.allowed(2));
  line.failWrites(true);
  EXPECT_FALSE(il.apply(line, 3));
  EXPECT_EQ(il.reason(3), InterlockReason::Fault);
  EXPECT_FALSE(line.level());
}

TEST(StatusLed, PatternsDifferPerState) {
  auto duty = [](LedState s) {
    int on = 0;
    for (std::int64_t ms = 0; ms < 1000; ++ms) on += ledLevel(s, ms * 1'000'000);
    return on;
  };
  EXPECT_EQ(duty(LedState::Tracking), 1000);
  EXPECT_EQ(duty(LedState::Degraded), 500);
  EXPECT_EQ(duty(LedState::Lost), 500);
  EXPECT_EQ(duty(LedState::Fault), 200);
  EXPECT_NE(ledLevel(LedState::Degraded, 150'000'000), ledLevel(LedState::Lost, 150'000'000));
}

TEST(SyncPulseTrain, ThirtyHertzActiveHighLongerThanEightMicroseconds) {
  const SyncPulseTrain s{33'333'333, 100'000, 1'000};
  EXPECT_GT(s.widthNs, 8'000);
  EXPECT_TRUE(s.levelAt(1'000));
  EXPECT_TRUE(s.levelAt(1'000 + 99'999));
  EXPECT_FALSE(s.levelAt(1'000 + 100'000));
  EXPECT_TRUE(s.levelAt(1'000 + 33'333'333));
  EXPECT_EQ(s.nextEdgeAfter(1'000 + 50), 1'000 + 100'000);
  EXPECT_EQ(s.nextEdgeAfter(1'000 + 200'000), 1'000 + 33'333'333);
}

}  // namespace
}  // namespace nasion::hal::gpio
