#include "nasion/firmware/StateMachine.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "nasion/firmware/SpscQueue.hpp"
#include "nasion/firmware/Threads.hpp"
#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::firmware {
namespace {

TEST(StateMachine, TrackingCoastingLostTrackingAndDegraded) {
  StateMachine sm({0.3});
  EXPECT_EQ(sm.state(), PipelineState::Boot);
  EXPECT_FALSE(sm.onFrame({0, true, 0})) << "no tracking before the devices are up";
  EXPECT_TRUE(sm.devicesFound());
  EXPECT_TRUE(sm.devicesReady());
  EXPECT_EQ(sm.state(), PipelineState::Acquire);
  EXPECT_FALSE(sm.onFrame({0, false, 0}));  // still acquiring
  EXPECT_TRUE(sm.onFrame({33'333, true, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Tracking);
  EXPECT_TRUE(sm.onFrame({66'667, false, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Coasting);
  EXPECT_FALSE(sm.onFrame({300'000, false, 0}));  // within 0.3 s of the last good pose
  EXPECT_TRUE(sm.onFrame({400'000, false, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Lost);
  EXPECT_TRUE(sm.onFrame({433'333, true, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Tracking);
  EXPECT_TRUE(sm.onFrame({466'667, true, 2}));  // the subordinate's color is gone
  EXPECT_EQ(sm.state(), PipelineState::Degraded);
  EXPECT_TRUE(sm.onFrame({500'000, true, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Tracking);
  EXPECT_TRUE(sm.fault("stage stalled"));
  EXPECT_FALSE(sm.onFrame({533'333, true, 0})) << "FAULT is terminal";
  EXPECT_STREQ(sm.reason(), "stage stalled");
}

// A face nearer than the depth cameras' range: DEGRADED with a reason that says what to do, and a
// change of reason within DEGRADED is news (DeviceStatus goes out).
TEST(StateMachine, AFaceTooNearForDepthIsDegradedWithItsOwnReason) {
  StateMachine sm({0.3});
  ASSERT_TRUE(sm.devicesFound());
  ASSERT_TRUE(sm.devicesReady());
  ASSERT_TRUE(sm.onFrame({0, true, 0}));
  EXPECT_TRUE(sm.onFrame({33'333, true, track::kDepthOutOfRange}));
  EXPECT_EQ(sm.state(), PipelineState::Degraded);
  EXPECT_STREQ(sm.reason(), kDepthOutOfRangeReason);
  EXPECT_FALSE(sm.onFrame({66'667, true, track::kDepthOutOfRange})) << "no news";
  EXPECT_TRUE(sm.onFrame({100'000, true, track::kSubordinateColorMissing})) << "another reason";
  EXPECT_EQ(sm.state(), PipelineState::Degraded);
  EXPECT_STREQ(sm.reason(), "a camera or a modality is missing or unusable");
  EXPECT_TRUE(sm.onFrame({133'333, true, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Tracking);
  EXPECT_STREQ(sm.reason(), "");
  // Not valid (the default): COASTING, then LOST with the reason, not "face lost".
  EXPECT_TRUE(sm.onFrame({166'667, false, track::kDepthOutOfRange}));
  EXPECT_EQ(sm.state(), PipelineState::Coasting);
  EXPECT_TRUE(sm.onFrame({500'000, false, track::kDepthOutOfRange}));
  EXPECT_EQ(sm.state(), PipelineState::Lost);
  EXPECT_STREQ(sm.reason(), kDepthOutOfRangeReason);
  EXPECT_FALSE(sm.onFrame({533'333, false, track::kDepthOutOfRange})) << "no news";
  EXPECT_TRUE(sm.onFrame({566'667, false, 0})) << "the face lost otherwise";
  EXPECT_STREQ(sm.reason(), "face lost");
}

// The rig check's flag: DEGRADED with its reason whether the pose is valid or not (the policy),
// the suspect state is not a loss, and agreement again goes back to TRACKING.
TEST(StateMachine, ACalibrationSuspectRigIsDegradedWithItsReason) {
  StateMachine sm({0.3});
  sm.devicesFound();
  sm.devicesReady();
  EXPECT_TRUE(sm.onFrame({33'333, true, 0}));
  EXPECT_TRUE(sm.onFrame({66'667, false, 32, 0, true}));  // invalidated by the policy
  EXPECT_EQ(sm.state(), PipelineState::Degraded);
  EXPECT_STREQ(sm.reason(), kCalibrationSuspectReason);
  EXPECT_FALSE(sm.onFrame({1'000'000, false, 32, 0, true})) << "not COASTING, not LOST";
  EXPECT_EQ(sm.state(), PipelineState::Degraded);
  EXPECT_TRUE(sm.onFrame({1'033'333, true, 2}));  // another reason to be DEGRADED: a change
  EXPECT_STRNE(sm.reason(), kCalibrationSuspectReason);
  EXPECT_TRUE(sm.onFrame({1'066'667, true, 32, 0, true}));  // valid but flagged (degraded policy)
  EXPECT_STREQ(sm.reason(), kCalibrationSuspectReason);
  EXPECT_TRUE(sm.onFrame({1'100'000, true, 0}));
  EXPECT_EQ(sm.state(), PipelineState::Tracking);
}

TEST(StateMachine, TimeAloneMovesItWhenNoFramesCome) {
  StateMachine sm({0.3, 1.0 / 30, 2.0});
  sm.devicesFound();
  sm.devicesReady();
  const std::int64_t t0 = 5'000'000'000;
  ASSERT_TRUE(sm.onFrame({500'000, true, 0, t0}));
  ASSERT_EQ(sm.state(), PipelineState::Tracking);
  EXPECT_FALSE(sm.onIdle(t0 + 50'000'000)) << "1.5 frame periods: jitter, not a loss";
  EXPECT_TRUE(sm.onIdle(t0 + 70'000'000));
  EXPECT_EQ(sm.state(), PipelineState::Coasting);
  EXPECT_FALSE(sm.onIdle(t0 + 290'000'000));
  EXPECT_TRUE(sm.onIdle(t0 + 310'000'000));
  EXPECT_EQ(sm.state(), PipelineState::Lost);
  EXPECT_FALSE(sm.onIdle(t0 + 1'900'000'000));
  EXPECT_TRUE(sm.onIdle(t0 + 2'100'000'000));
  EXPECT_EQ(sm.state(), PipelineState::Fault);
  EXPECT_STREQ(sm.reason(), "no frames from the cameras");
  EXPECT_FALSE(sm.onFrame({3'000'000, true, 0, t0 + 2'200'000'000})) << "FAULT is terminal";
}

TEST(StateMachine, NoFrameEverIsAFaultToo) {
  StateMachine sm({0.3, 1.0 / 30, 2.0});
  sm.devicesFound();
  sm.devicesReady();
  EXPECT_FALSE(sm.onIdle(1'000'000'000));  // the clock starts
  EXPECT_FALSE(sm.onIdle(2'500'000'000));
  EXPECT_EQ(sm.state(), PipelineState::Acquire);
  EXPECT_TRUE(sm.onIdle(3'100'000'000));
  EXPECT_EQ(sm.state(), PipelineState::Fault);
}

TEST(StateMachine, AFaultFromAnotherThreadIsAppliedByTheOwner) {
  StateMachine sm;
  sm.devicesFound();
  sm.devicesReady();
  ASSERT_TRUE(sm.onFrame({0, true, 0, 1}));
  std::thread other([&] { sm.requestFault("watchdog: publish stage stalled"); });
  other.join();
  EXPECT_EQ(sm.state(), PipelineState::Tracking) << "not until the owner applies it";
  EXPECT_TRUE(sm.applyRequests());
  EXPECT_EQ(sm.state(), PipelineState::Fault);
  EXPECT_STREQ(sm.reason(), "watchdog: publish stage stalled");
  sm.requestFault("a second reason");
  EXPECT_FALSE(sm.applyRequests());
  EXPECT_STREQ(sm.reason(), "watchdog: publish stage stalled") << "the first reason stands";
}

TEST(SpscQueue, HandsOverEverythingInOrderBetweenThreads) {
  SpscQueue<int, 8> q;
  constexpr int kN = 100'000;
  std::thread producer = startThread(ThreadId::CaptureMaster, *board::findBoard("loopback"), [&] {
    for (int i = 0; i < kN;) {
      int v = i;
      if (q.tryPush(v)) ++i;
    }
  });
  int expected = 0, v = 0;
  while (expected < kN) {
    if (q.pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    }
  }
  producer.join();
  EXPECT_EQ(q.size(), 0u);
  EXPECT_FALSE(q.pop(v));
}

}  // namespace
}  // namespace nasion::firmware
