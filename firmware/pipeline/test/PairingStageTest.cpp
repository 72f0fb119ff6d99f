#include "nasion/firmware/PairingStage.hpp"

#include <gtest/gtest.h>

namespace nasion::firmware {
namespace {

constexpr std::int64_t kPeriod = 33'333;
constexpr std::int64_t kDelay = 160;

struct Rig {
  explicit Rig(bool fast) : pairing(q[0], q[1], done[0], done[1], {30, kDelay, fast, 12}) {}
  hal::FramePool pools[2] = {{{16, 16, 16}, 16}, {{16, 16, 16}, 16}};
  CaptureQueue q[2];
  Heartbeat done[2];
  PairingStage pairing;
  void push(int d, std::int64_t tUs, std::int64_t hostNs = 0) {
    hal::PooledCapture c;
    c.frame = pools[d].acquire();
    c.capture.deviceTimestampUs = tUs + (d == 1 ? kDelay : 0);
    c.capture.hostTimestampNs = hostNs;
    ASSERT_TRUE(q[d].tryPush(c));
  }
};

TEST(PairingStage, PacedTakesTheNewestPairAndSkipsTheOlder) {
  Rig r(false);
  for (int k = 0; k < 3; ++k) {
    r.push(0, k * kPeriod);
    r.push(1, k * kPeriod);
  }
  hal::CapturePair p;
  ASSERT_EQ(r.pairing.next(p, 0), PairingOutcome::Work);
  EXPECT_FALSE(p.alone());
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 2 * kPeriod);
  EXPECT_EQ(r.pairing.counters().skippedPairs, 2u);
  EXPECT_EQ(r.pairing.next(p, 0), PairingOutcome::Idle);
}

TEST(PairingStage, AMasterWaitingTwoFramePeriodsGoesAlone) {
  Rig r(false);
  r.push(0, 0, 1'000'000'000);
  hal::CapturePair p;
  EXPECT_EQ(r.pairing.next(p, 1'000'000'000 + 2 * kPeriod * 1000 - 1), PairingOutcome::Idle);
  ASSERT_EQ(r.pairing.next(p, 1'000'000'000 + 2 * kPeriod * 1000 + 1), PairingOutcome::Work);
  EXPECT_TRUE(p.alone());
  EXPECT_EQ(r.pairing.counters().masterAlone, 1u);
}

TEST(PairingStage, FastKeepsEveryCaptureAndEndsWhenBothStreamsEnd) {
  Rig r(true);
  for (int k = 0; k < 5; ++k) r.push(0, k * kPeriod, 1);  // an old host time: no timeout in fast
  for (int k = 0; k < 3; ++k) r.push(1, k * kPeriod);
  r.done[0].finish();
  r.done[1].finish();
  std::vector<std::int64_t> masters;
  std::vector<bool> alone;
  hal::CapturePair p;
  for (PairingOutcome o; (o = r.pairing.next(p, 1'000'000'000'000)) != PairingOutcome::Ended;) {
    ASSERT_EQ(o, PairingOutcome::Work);
    masters.push_back(p.master.capture.deviceTimestampUs);
    alone.push_back(p.alone());
  }
  EXPECT_EQ(masters,
            (std::vector<std::int64_t>{0, kPeriod, 2 * kPeriod, 3 * kPeriod, 4 * kPeriod}));
  EXPECT_EQ(alone, (std::vector<bool>{false, false, false, true, true}));
  EXPECT_EQ(r.pairing.counters().skippedPairs, 0u);
}

TEST(PairingStage, FastNeverTakesMoreThanThePairerHolds) {
  Rig r(true);
  for (int k = 0; k < 8; ++k) r.push(0, k * kPeriod);  // the subordinate is behind
  hal::CapturePair p;
  EXPECT_EQ(r.pairing.next(p, 0), PairingOutcome::Idle);
  for (int k = 0; k < 8; ++k) r.push(1, k * kPeriod);
  for (int k = 0; k < 8; ++k) {
    ASSERT_EQ(r.pairing.next(p, 0), PairingOutcome::Work) << k;
    EXPECT_FALSE(p.alone());
  }
  EXPECT_EQ(r.pairing.counters().unmatchedMaster, 0u);
}

}  // namespace
}  // namespace nasion::firmware
