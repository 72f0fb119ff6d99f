#include "nasion/hal/gpio/Trigger.hpp"

#include <gtest/gtest.h>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::hal::gpio {
namespace {

TEST(Trigger, BounceIsMergedIntoOnePulse) {
  TriggerFilter f({Edge::Rising, 200'000, 1000.0, 20'000'000});
  EXPECT_EQ(f.process({1'000'000'000, true}), EdgeVerdict::Pulse);
  EXPECT_EQ(f.process({1'000'050'000, true}), EdgeVerdict::Bounce);  // 50 us later
  EXPECT_EQ(f.process({1'000'199'999, true}), EdgeVerdict::Bounce);
  EXPECT_EQ(f.process({1'000'300'000, true}), EdgeVerdict::Pulse);  // 300 us: a new pulse
  EXPECT_EQ(f.counters().pulses, 2u);
  EXPECT_EQ(f.counters().bounces, 2u);
}

TEST(Trigger, OnlyTheConfiguredEdgeCounts) {
  TriggerFilter rising({Edge::Rising, 0, 1000.0, 20'000'000});
  EXPECT_EQ(rising.process({1'000'000, false}), EdgeVerdict::WrongEdge);
  EXPECT_EQ(rising.process({2'000'000, true}), EdgeVerdict::Pulse);
  TriggerFilter falling({Edge::Falling, 0, 1000.0, 20'000'000});
  EXPECT_EQ(falling.process({1'000'000, true}), EdgeVerdict::WrongEdge);
  EXPECT_EQ(falling.process({2'000'000, false}), EdgeVerdict::Pulse);
  TriggerFilter both({Edge::Both, 0, 1000.0, 20'000'000});
  EXPECT_EQ(both.process({1'000'000, true}), EdgeVerdict::Pulse);
  EXPECT_EQ(both.process({2'000'000, false}), EdgeVerdict::Pulse);
}

TEST(Trigger, ARepetitiveTmsTrainLosesNoPulse) {
  // 20 trains of 50 pulses at 100 Hz (rTMS), 2 s apart, each pulse with two bounces.
  TriggerFilter f({});
  std::uint64_t accepted = 0;
  for (int train = 0; train < 20; ++train) {
    for (int k = 0; k < 50; ++k) {
      const std::int64_t t = 10'000'000'000LL + train * 2'000'000'000LL + k * 10'000'000LL;
      accepted += f.process({t, true}) == EdgeVerdict::Pulse;
      f.process({t + 20'000, false});
      f.process({t + 40'000, true});
    }
  }
  EXPECT_EQ(accepted, 1000u);
  EXPECT_EQ(f.counters().storms, 0u);
}

TEST(Trigger, AStormIsRateLimitedCountedAndEnds) {
  TriggerFilter f({Edge::Rising, 200'000, 1000.0, 20'000'000});
  SimInput line(1 << 16);
  // 10 kHz of edges for 200 ms (a loose wire), then quiet, then a real pulse.
  for (int i = 0; i < 2000; ++i) line.inject({1'000'000'000 + i * 100'000LL, i % 2 == 0});
  line.inject({1'500'000'000, true});
  EdgeEvent buf[256];
  std::uint64_t pulses = 0, stormEdges = 0;
  std::size_t n;
  while ((n = line.read(buf)) > 0) {
    for (std::size_t i = 0; i < n; ++i) {
      const EdgeVerdict v = f.process(buf[i]);
      pulses += v == EdgeVerdict::Pulse;
      stormEdges += v == EdgeVerdict::Storm;
    }
  }
  EXPECT_EQ(f.counters().storms, 1u);
  EXPECT_GT(stormEdges, 1900u);  // almost everything swallowed and counted
  EXPECT_LE(pulses, 12u);        // at most the edges before the storm was recognised, plus one
  EXPECT_FALSE(f.storming());    // the quiet 300 ms ended it: the last pulse got through
  EXPECT_EQ(f.counters().pulses, pulses);
}

TEST(Trigger, SimInputCountsOverflowNeverBlocks) {
  SimInput line(4);
  for (int i = 0; i < 10; ++i) line.inject({i, true});
  EXPECT_EQ(line.overflowed(), 6u);
  EdgeEvent buf[8];
  EXPECT_EQ(line.read(buf), 4u);
  EXPECT_EQ(line.read(buf), 0u);
}

}  // namespace
}  // namespace nasion::hal::gpio
