#include "nasion/firmware/GpioStage.hpp"

#include <gtest/gtest.h>

#include <string>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

constexpr std::int64_t kPeriodNs = 33'333'333;

struct Rig {
  explicit Rig(TargetCheck check = TargetCheck::OnTracking) {
    trigger = std::move(sim.requestInput("TMS_TRIGGER", hal::gpio::Edge::Rising).value());
    interlock = std::move(sim.requestOutput("INTERLOCK").value());
    led = std::move(sim.requestOutput("LED").value());
    heartbeat = std::move(sim.requestOutput("HEARTBEAT").value());
    confirm = std::move(sim.requestInput("CONFIRM", hal::gpio::Edge::Rising).value());
    GpioStageConfig c;
    c.interlock.maxPoseAgeNs = kPeriodNs * 3 / 2;
    c.targetCheck = check;
    c.holdNs = 0;
    stage = std::make_unique<GpioStage>(
        q, triggers,
        GpioLines{trigger.get(), interlock.get(), led.get(), heartbeat.get(), confirm.get()}, c);
  }
  // A pose captured at hostNs (its age runs from there, whenever it reaches the stage).
  void pose(std::int64_t hostNs, bool valid, PipelineState s = PipelineState::Tracking,
            double xMm = 0) {
    GpioPose g{hostNs / 1000, hostNs,
               hostNs,        core::Se3(core::Mat3::Identity(), core::Vec3(xMm, 0, 700)),
               valid,         s};
    ASSERT_TRUE(q.tryPush(g));
  }
  hal::gpio::SimBackend sim{{"TMS_TRIGGER", "INTERLOCK", "LED", "HEARTBEAT", "CONFIRM"}};
  std::unique_ptr<hal::gpio::InputLine> trigger, confirm;
  std::unique_ptr<hal::gpio::OutputLine> interlock, led, heartbeat;
  GpioQueue q;
  TriggerStage triggers{{}, kPeriodNs / 1000, nullptr};
  std::unique_ptr<GpioStage> stage;
};

TEST(GpioStage, TheInterlockIsHighOnlyWhileAFreshValidPoseIsOnTarget) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  r.stage->step(t0);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "no pose yet";
  r.pose(t0, true);
  r.stage->step(t0 + 1'000'000);
  EXPECT_TRUE(r.sim.output("INTERLOCK")->level()) << "checked on tracking, valid and fresh";
  EXPECT_TRUE(r.sim.output("LED")->level()) << "tracking: LED on";
  r.stage->step(t0 + 2 * kPeriodNs);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "no pose for two frame periods";
  r.pose(t0 + 2 * kPeriodNs, false, PipelineState::Coasting);
  r.stage->step(t0 + 2 * kPeriodNs + 1'000'000);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "an invalid pose";
  EXPECT_EQ(r.stage->counters().interlockRises, 1u);
}

TEST(GpioStage, ALatePoseNeverRaisesTheInterlock) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  // Captured at t0, but the tracker fell behind: it reaches the gpio thread 200 ms later.
  r.pose(t0, true);
  r.stage->step(t0 + 200'000'000);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "a pose 200 ms old is not fresh";
  // On time again: high; and once the poses fall behind, low although they keep arriving.
  r.pose(t0 + 7 * kPeriodNs, true);
  r.stage->step(t0 + 7 * kPeriodNs + 5'000'000);
  EXPECT_TRUE(r.sim.output("INTERLOCK")->level());
  for (int k = 8; k < 14; ++k) {
    r.pose(t0 + k * kPeriodNs, true);
    r.stage->step(t0 + k * kPeriodNs + 80'000'000);  // each 80 ms late
    EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "frame " << k;
  }
}

TEST(GpioStage, OnlyAFullyTrackedPoseHoldsTheInterlockHigh) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  r.pose(t0, true);
  r.stage->step(t0 + 1'000'000);
  ASSERT_TRUE(r.sim.output("INTERLOCK")->level());
  r.pose(t0 + kPeriodNs, true, PipelineState::Degraded);  // valid, but one camera missing
  r.stage->step(t0 + kPeriodNs + 1'000'000);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "DEGRADED";
  r.pose(t0 + 2 * kPeriodNs, true, PipelineState::Coasting);
  r.stage->step(t0 + 2 * kPeriodNs + 1'000'000);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level()) << "COASTING";
  r.pose(t0 + 3 * kPeriodNs, true);
  r.stage->step(t0 + 3 * kPeriodNs + 1'000'000);
  EXPECT_TRUE(r.sim.output("INTERLOCK")->level()) << "TRACKING again";
}

TEST(GpioStage, AFaultHoldsTheInterlockLow) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  r.pose(t0, true);
  r.stage->step(t0 + 1'000'000);
  ASSERT_TRUE(r.sim.output("INTERLOCK")->level());
  r.stage->fault();
  r.pose(t0 + kPeriodNs, true);
  r.stage->step(t0 + kPeriodNs + 1'000'000);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level());
  EXPECT_TRUE(r.stage->interlockLow());
}

TEST(GpioStage, InClinicalModeOnlyTheOperatorsConfirmationRaisesTheInterlock) {
  Rig r(TargetCheck::Operator);
  const std::int64_t t0 = 1'000'000'000;
  const auto at = [&](int k) { return t0 + k * kPeriodNs; };
  const auto high = [&] { return r.sim.output("INTERLOCK")->level(); };
  hal::gpio::EdgeSink* pedal = r.sim.edgeSink("CONFIRM");
  ASSERT_NE(pedal, nullptr);
  pedal->inject({t0 - 500'000'000, true});  // before any pose: does not take
  r.stage->step(t0 - 400'000'000);
  EXPECT_EQ(r.stage->counters().confirms, 1u);
  EXPECT_EQ(r.stage->counters().confirmsWithoutPose, 1u);
  r.pose(at(0), true);
  r.stage->step(at(0) + 1'000'000);
  EXPECT_FALSE(high()) << "tracking and still, but nobody confirmed (the early one did not take)";
  pedal->inject({at(0) + 2'000'000, true});
  pedal->inject({at(0) + 2'000'000 + 3'000'000, false});  // contact bounce
  pedal->inject({at(0) + 2'000'000 + 4'000'000, true});
  r.pose(at(1), true, PipelineState::Tracking, 0.5);
  r.stage->step(at(1) + 1'000'000);
  EXPECT_TRUE(high()) << "confirmed, tracked, still";
  EXPECT_EQ(r.stage->counters().confirms, 2u) << "a bouncing press is one confirmation";
  r.pose(at(2), true, PipelineState::Tracking, 4.0);  // the head moves past 3 mm
  r.stage->step(at(2) + 1'000'000);
  EXPECT_FALSE(high());
  r.pose(at(3), true, PipelineState::Tracking, 0.0);  // and back
  r.stage->step(at(3) + 1'000'000);
  EXPECT_FALSE(high()) << "moving away spent the confirmation";
  pedal->inject({at(3) + 2'000'000, true});
  r.pose(at(4), true);
  r.stage->step(at(4) + 1'000'000);
  EXPECT_TRUE(high()) << "a new confirmation";
  EXPECT_EQ(r.stage->counters().confirms, 3u);
  EXPECT_EQ(r.stage->counters().confirmsWithoutPose, 1u);
}

TEST(GpioStage, TheHeartbeatLineTogglesUntilAFault) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  const hal::gpio::SimOutput* beat = r.sim.output("HEARTBEAT");
  std::uint64_t edges = 0;
  bool last = beat->level();
  for (int ms = 0; ms < 100; ++ms) {
    r.stage->step(t0 + ms * 1'000'000LL);
    if (beat->level() != last) ++edges, last = beat->level();
  }
  EXPECT_GE(edges, 18u) << "a 100 Hz square wave: an edge every 5 ms";
  EXPECT_LE(edges, 21u);
  r.stage->fault("test");
  edges = 0;
  for (int ms = 100; ms < 200; ++ms) {
    r.stage->step(t0 + ms * 1'000'000LL);
    if (beat->level() != last) ++edges, last = beat->level();
  }
  EXPECT_LE(edges, 1u) << "after a fault at most the fall to low";
  EXPECT_FALSE(beat->level()) << "the relay drops";
  EXPECT_STREQ(r.stage->faultReason(), "test");
}

TEST(GpioStage, AStormingTriggerHoldsTheInterlockLow) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  r.pose(t0, true);
  r.stage->step(t0 + 1'000'000);
  ASSERT_TRUE(r.sim.output("INTERLOCK")->level());
  hal::gpio::EdgeSink* sink = r.sim.edgeSink("TMS_TRIGGER");
  for (int i = 0; i < 400; ++i) sink->inject({t0 + 2'000'000 + i * 100'000LL, true});  // 10 kHz
  r.pose(t0 + kPeriodNs, true);
  r.stage->step(t0 + kPeriodNs + 1'000'000);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level());
  ASSERT_NE(r.stage->faultReason(), nullptr);
  EXPECT_NE(std::string(r.stage->faultReason()).find("storming"), std::string::npos);
}

TEST(GpioStage, EveryPulseIsResolvedAndTheOutputsEndLow) {
  Rig r;
  const std::int64_t t0 = 1'000'000'000;
  for (int k = 0; k < 10; ++k) r.pose(t0 + k * kPeriodNs, true);
  r.stage->step(t0 + 10 * kPeriodNs);
  hal::gpio::EdgeSink* sink = r.sim.edgeSink("TMS_TRIGGER");
  ASSERT_NE(sink, nullptr);
  sink->inject({t0 + 3 * kPeriodNs, true});
  sink->inject({t0 + 6 * kPeriodNs, true});
  r.stage->step(t0 + 10 * kPeriodNs + 1'000'000);
  sink->inject({t0 + 9 * kPeriodNs, true});
  r.stage->finish();
  EXPECT_EQ(r.triggers.counters().pulses, 3u);
  EXPECT_EQ(r.triggers.counters().invalidPoses, 0u);
  EXPECT_FALSE(r.sim.output("INTERLOCK")->level());
  EXPECT_FALSE(r.sim.output("LED")->level());
}

}  // namespace
}  // namespace nasion::firmware
