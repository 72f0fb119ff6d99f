#include "nasion/firmware/GpioStage.hpp"

#include <gtest/gtest.h>

#include <string>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

constexpr std::int64_t kPeriodNs = 33'333'333;

struct Rig {
  Rig() {
    trigger = std::move(sim.requestInput("TMS_TRIGGER", hal::gpio::Edge::Rising).value());
    interlock = std::move(sim.requestOutput("INTERLOCK").value());
    led = std::move(sim.requestOutput("LED").value());
    heartbeat = std::move(sim.requestOutput("HEARTBEAT").value());
    GpioStageConfig c;
    c.interlock.maxPoseAgeNs = kPeriodNs * 3 / 2;
    c.targetCheck = TargetCheck::OnTracking;
    c.holdNs = 0;
    stage = std::make_unique<GpioStage>(
        q, triggers, GpioLines{trigger.get(), interlock.get(), led.get(), heartbeat.get()}, c);
  }
  // A pose captured at hostNs (its age runs from there, whenever it reaches the stage).
  void pose(std::int64_t hostNs, bool valid, PipelineState s = PipelineState::Tracking) {
    GpioPose g{hostNs / 1000, hostNs, hostNs, core::Se3(), valid, s};
    ASSERT_TRUE(q.tryPush(g));
  }
  hal::gpio::SimBackend sim{{"TMS_TRIGGER", "INTERLOCK", "LED", "HEARTBEAT"}};
  std::unique_ptr<hal::gpio::InputLine> trigger;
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
