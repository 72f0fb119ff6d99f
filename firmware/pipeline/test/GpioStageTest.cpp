#include "nasion/firmware/GpioStage.hpp"

#include <gtest/gtest.h>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

constexpr std::int64_t kPeriodNs = 33'333'333;

struct Rig {
  Rig() {
    trigger = std::move(sim.requestInput("TMS_TRIGGER", hal::gpio::Edge::Rising).value());
    interlock = std::move(sim.requestOutput("INTERLOCK").value());
    led = std::move(sim.requestOutput("LED").value());
    GpioStageConfig c;
    c.interlock.framePeriodNs = kPeriodNs * 3 / 2;
    c.targetCheck = TargetCheck::OnTracking;
    c.holdNs = 0;
    stage = std::make_unique<GpioStage>(q, triggers,
                                        GpioLines{trigger.get(), interlock.get(), led.get()}, c);
  }
  void pose(std::int64_t hostNs, bool valid, PipelineState s = PipelineState::Tracking) {
    GpioPose g{hostNs / 1000, hostNs, core::Se3(), valid, s};
    ASSERT_TRUE(q.tryPush(g));
  }
  hal::gpio::SimBackend sim{{"TMS_TRIGGER", "INTERLOCK", "LED"}};
  std::unique_ptr<hal::gpio::InputLine> trigger;
  std::unique_ptr<hal::gpio::OutputLine> interlock, led;
  GpioQueue q;
  TriggerStage triggers{{}, kPeriodNs / 1000, nullptr, nullptr};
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
