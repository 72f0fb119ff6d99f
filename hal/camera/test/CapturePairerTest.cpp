#include "nasion/hal/camera/CapturePairer.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "nasion/tracking/core/Random.hpp"

namespace nasion::hal {
namespace {

constexpr std::int64_t kPeriod = 33'333;
constexpr std::int64_t kSubDelay = 160;

struct Rig {
  explicit Rig(PairingConfig c = {30, kSubDelay, 4}) : pairer(c) {}
  FramePool masterPool{{16, 16, 16}, 8};
  FramePool subPool{{16, 16, 16}, 8};
  CapturePairer pairer;

  PooledCapture make(FramePool& pool, std::int64_t t) {
    PooledCapture c;
    c.frame = pool.acquire();
    c.capture.deviceTimestampUs = t;
    return c;
  }
  void master(std::int64_t t) { pairer.pushMaster(make(masterPool, t)); }
  void sub(std::int64_t t) { pairer.pushSubordinate(make(subPool, t)); }
};

TEST(CapturePairer, PairsBySubordinateDelayWithinHalfAFramePeriod) {
  Rig r;
  EXPECT_EQ(r.pairer.toleranceUs(), kPeriod / 2);
  for (int k = 0; k < 5; ++k) {
    r.master(1'000'000 + k * kPeriod);
    r.sub(1'000'000 + k * kPeriod + kSubDelay + (k % 2 ? 300 : -200));  // jitter
    CapturePair p;
    ASSERT_TRUE(r.pairer.pop(p)) << k;
    EXPECT_EQ(p.master.capture.deviceTimestampUs, 1'000'000 + k * kPeriod);
    EXPECT_EQ(p.skewUs, k % 2 ? 300 : -200);
    EXPECT_FALSE(r.pairer.pop(p));
  }
  EXPECT_EQ(r.pairer.counters().pairs, 5u);
  EXPECT_EQ(r.masterPool.inUse(), 0u);  // popped pairs released their buffers
}

// Wired sync lost: the subordinate's clock runs away from the master's by 2 ms a frame. Within
// the wired-sync tolerance the frames pair; beyond it they are two moments, never one pair, even
// while the skew is still under half a frame period.
TEST(CapturePairer, InWiredSyncASkewBeyondTheSyncToleranceIsNoPair) {
  PairingConfig c{30, kSubDelay, 4};
  c.syncToleranceUs = 1000;
  Rig r(c);
  EXPECT_EQ(r.pairer.toleranceUs(), 1000);
  std::vector<std::int64_t> skews;
  for (int k = 0; k < 8; ++k) {
    r.master(1'000'000 + k * kPeriod);
    r.sub(1'000'000 + k * kPeriod + kSubDelay + k * 2000);
    CapturePair p;
    while (r.pairer.pop(p)) skews.push_back(p.skewUs);
  }
  EXPECT_EQ(skews, (std::vector<std::int64_t>{0}));
  EXPECT_EQ(r.pairer.counters().pairs, 1u);
  // The drifting clock comes round to alignment a frame period later: still two moments, so the
  // pairs are not trusted until the sync has held for kSyncSettlePairs pairs in a row; their
  // masters come out alone.
  PairingConfig a{30, kSubDelay, 4};
  a.syncToleranceUs = 1000;
  a.masterAlone = true;
  Rig s(a);
  int alone = 0, paired = 0;
  for (int k = 0; k < 80; ++k) {
    const std::int64_t drift = k < 3 ? 0 : k < 6 ? 10'000 : 0;  // lost for three frames
    s.master(2'000'000 + k * kPeriod);
    s.sub(2'000'000 + k * kPeriod + kSubDelay + drift);
    CapturePair p;
    while (s.pairer.pop(p)) (p.alone() ? alone : paired) += 1;
  }
  EXPECT_EQ(s.pairer.counters().unsynced, 30u);
  EXPECT_GE(alone, 33) << "the three lost frames and the thirty settling ones";
  EXPECT_GE(paired, 3 + 40) << "before the loss, and after it settled";
  PairingConfig loose{30, kSubDelay, 4};
  EXPECT_EQ(CapturePairer(loose).toleranceUs(), kPeriod / 2) << "free-running: half a frame";
}

// Live wired sync: both devices expose on the master's pulse, so the two captures of one trigger
// arrive at the host together (here within 2 ms, either first) whatever the device clocks read.
struct LiveRig {
  explicit LiveRig(PairPolicy policy = PairPolicy::Newest)
      : r([&] {
          PairingConfig c{30, kSubDelay, 4};
          c.syncToleranceUs = 1000;
          c.masterAlone = true;
          c.policy = policy;
          c.resyncFromHostTimes = true;
          return c;
        }()) {}
  // Frame k of both devices: the subordinate's clock reads `subOffsetUs` more from then on.
  void frame(int k, std::int64_t subOffsetUs) {
    const std::int64_t hostNs = 50'000'000'000 + k * kPeriod * 1000;
    const std::int64_t jitterNs = (k % 3 - 1) * 2'000'000;
    PooledCapture m = r.make(r.masterPool, 1'000'000 + k * kPeriod);
    m.capture.hostTimestampNs = hostNs;
    PooledCapture s = r.make(r.subPool, 1'000'000 + k * kPeriod + kSubDelay + subOffsetUs);
    s.capture.hostTimestampNs = hostNs + jitterNs;
    if (jitterNs < 0) {
      r.pairer.pushSubordinate(std::move(s));
      r.pairer.pushMaster(std::move(m));
    } else {
      r.pairer.pushMaster(std::move(m));
      r.pairer.pushSubordinate(std::move(s));
    }
    CapturePair p;
    while (r.pairer.pop(p)) {
      if (p.alone()) {
        ++alone;
      } else {
        ++paired;
        // A pair is one trigger's two captures: the same frame index on both devices.
        EXPECT_EQ(p.subordinate.capture.deviceTimestampUs - subOffsetUs - kSubDelay,
                  p.master.capture.deviceTimestampUs)
            << "frame " << k;
        if (firstPairAfter < 0 && k >= jumpAt) firstPairAfter = k;
      }
    }
  }
  Rig r;
  int alone = 0, paired = 0, jumpAt = 1 << 30, firstPairAfter = -1;
};

TEST(CapturePairer, LiveAClockJumpIsResynchronisedFromArrivalTimes) {
  // +250 ms: 7.5 frame periods, so no capture of the other device is within the tolerance.
  // +2 frames exactly: device times line up captures of two moments 67 ms apart, which the
  // pairer still holds; their arrivals do not, and they are never paired (frame() checks).
  // -7 frames: the subordinate's next 7 captures go back in time and are dropped (counted).
  for (const std::int64_t jump :
       {std::int64_t{250'000}, std::int64_t{2 * kPeriod}, std::int64_t{-7 * kPeriod}}) {
    for (const PairPolicy policy : {PairPolicy::Newest, PairPolicy::Every}) {
      LiveRig l(policy);
      for (int k = 0; k < 30; ++k) l.frame(k, 0);
      EXPECT_EQ(l.paired, 30) << jump;
      l.jumpAt = 30;
      for (int k = 30; k < 120; ++k) l.frame(k, jump);
      const PairingCounters& c = l.r.pairer.counters();
      EXPECT_EQ(c.resyncs, 1u) << jump;
      EXPECT_EQ(l.r.pairer.clockOffsetUs(), jump);
      // Re-synchronised on the thirtieth capture matched by arrival after the jump; every later
      // frame pairs again.
      const auto back = static_cast<int>(c.backwardsSubordinate);
      EXPECT_EQ(back, jump < 0 ? 7 : 0);
      EXPECT_GE(l.firstPairAfter, 30 + back + CapturePairer::kResyncPairs - 1) << jump;
      EXPECT_LE(l.firstPairAfter, 30 + back + CapturePairer::kResyncPairs + 2) << jump;
      if (jump == 2 * kPeriod) {
        EXPECT_GT(c.unsynced, 0u) << "lined up by device time, not by arrival";
      }
      EXPECT_GE(l.paired, 30 + 120 - l.firstPairAfter - 2) << jump;
    }
  }
}

TEST(CapturePairer, LiveNoResyncWithoutAConstantOffsetOrFromReplays) {
  // Sync lost (a drifting clock): the arrival-matched offsets never agree for a second.
  LiveRig drift;
  for (int k = 0; k < 120; ++k) drift.frame(k, k < 30 ? 0 : (k - 30) * 2000 + 5000);
  EXPECT_EQ(drift.r.pairer.counters().resyncs, 0u);
  EXPECT_EQ(drift.paired, 30);
  // A replay (resyncFromHostTimes off): the jump leaves the master alone, as before.
  PairingConfig c{30, kSubDelay, 4};
  c.syncToleranceUs = 1000;
  c.masterAlone = true;
  c.policy = PairPolicy::Newest;
  Rig r(c);
  int paired = 0;
  for (int k = 0; k < 120; ++k) {
    PooledCapture m = r.make(r.masterPool, 1'000'000 + k * kPeriod);
    m.capture.hostTimestampNs = 50'000'000'000 + k * kPeriod * 1000;
    PooledCapture s =
        r.make(r.subPool, 1'000'000 + k * kPeriod + kSubDelay + (k < 30 ? 0 : 250'000));
    s.capture.hostTimestampNs = m.capture.hostTimestampNs;
    r.pairer.pushMaster(std::move(m));
    r.pairer.pushSubordinate(std::move(s));
    CapturePair p;
    while (r.pairer.pop(p)) paired += p.alone() ? 0 : 1;
  }
  EXPECT_EQ(r.pairer.counters().resyncs, 0u);
  EXPECT_EQ(paired, 30);
}

TEST(CapturePairer, UnmatchedCapturesAreCountedNeverPaired) {
  Rig r;
  const std::int64_t t0 = 5'000'000;
  r.master(t0);
  r.sub(t0 + kSubDelay);
  r.master(t0 + kPeriod);  // its subordinate frame was lost
  r.master(t0 + 2 * kPeriod);
  r.sub(t0 + 2 * kPeriod + kSubDelay);
  r.sub(t0 + 3 * kPeriod + kSubDelay);  // its master frame was lost
  r.master(t0 + 4 * kPeriod);
  r.sub(t0 + 4 * kPeriod + kSubDelay);
  std::vector<std::int64_t> paired;
  CapturePair p;
  while (r.pairer.pop(p)) paired.push_back(p.master.capture.deviceTimestampUs - t0);
  EXPECT_EQ(paired, (std::vector<std::int64_t>{0, 2 * kPeriod, 4 * kPeriod}));
  EXPECT_EQ(r.pairer.counters().unmatchedMaster, 1u);
  EXPECT_EQ(r.pairer.counters().unmatchedSubordinate, 1u);
  // Skipped frames are seen in each device's own timestamps.
  EXPECT_EQ(r.pairer.counters().skippedSubordinate, 1u);
  EXPECT_EQ(r.pairer.counters().skippedMaster, 1u);
}

TEST(CapturePairer, ToleranceIsHalfAFramePeriodInclusive) {
  Rig r;
  r.master(0);
  r.sub(kSubDelay + kPeriod / 2 + 1);  // just outside: the master is dropped, never paired
  CapturePair p;
  EXPECT_FALSE(r.pairer.pop(p));
  EXPECT_EQ(r.pairer.counters().unmatchedMaster, 1u);
  r.master(kPeriod);  // now the same subordinate capture is within tolerance of this one
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_EQ(p.skewUs, (kPeriod / 2 + 1) - kPeriod);
  r.master(2 * kPeriod);
  r.sub(2 * kPeriod + kSubDelay - kPeriod / 2);  // exactly at the tolerance: paired
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_EQ(p.skewUs, -kPeriod / 2);
  EXPECT_EQ(r.pairer.counters().pairs, 2u);
}

TEST(CapturePairer, BackwardsTimestampsAreDroppedAndCounted) {
  Rig r;
  r.master(10 * kPeriod);
  r.master(9 * kPeriod);   // backwards
  r.master(10 * kPeriod);  // repeated
  EXPECT_EQ(r.pairer.counters().backwardsMaster, 2u);
  r.sub(10 * kPeriod + kSubDelay);
  CapturePair p;
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 10 * kPeriod);
  EXPECT_EQ(r.masterPool.inUse(), 1u);  // only the popped pair's buffer is still held
}

TEST(CapturePairer, ADeadSubordinateNeverBlocksTheMasterQueue) {
  Rig r;
  for (int k = 0; k < 20; ++k) r.master(k * kPeriod);  // bounded: oldest dropped as unmatched
  EXPECT_EQ(r.pairer.counters().unmatchedMaster, 16u);
  EXPECT_LE(r.masterPool.inUse(), 4u);
  r.sub(19 * kPeriod + kSubDelay);
  CapturePair p;
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 19 * kPeriod);
  r.pairer.clear();
}

PairingConfig newest() {
  return {30, kSubDelay, 8, PairPolicy::Newest, true};
}

TEST(CapturePairer, NewestTakesTheNewestPairAndCountsTheOlderAsSkipped) {
  Rig r(newest());
  for (int k = 0; k < 3; ++k) {
    r.master(k * kPeriod);
    r.sub(k * kPeriod + kSubDelay);
  }
  CapturePair p;
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_FALSE(p.alone());
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 2 * kPeriod);
  EXPECT_EQ(p.subordinate.capture.deviceTimestampUs, 2 * kPeriod + kSubDelay);
  EXPECT_EQ(r.pairer.counters().skippedPairs, 2u);
  EXPECT_EQ(r.pairer.counters().unmatchedSubordinate, 2u);
  EXPECT_FALSE(r.pairer.pop(p));
  EXPECT_EQ(r.masterPool.inUse(), 1u);  // only the pair handed out
  EXPECT_EQ(r.subPool.inUse(), 1u);
}

TEST(CapturePairer, NewestSkipsTheOldestMasterWhenItHoldsNoMore) {
  Rig r({30, kSubDelay, 2, PairPolicy::Newest, true});
  for (int k = 0; k < 5; ++k) r.master(k * kPeriod);
  EXPECT_EQ(r.pairer.held(0), 2u);
  EXPECT_EQ(r.pairer.counters().skippedPairs, 3u) << "skipped, as a newer pair would skip them";
  EXPECT_EQ(r.pairer.counters().unmatchedMaster, 0u);
}

TEST(CapturePairer, NewestWaitsForAPartnerThatMayStillCome) {
  Rig r(newest());
  r.master(0);
  CapturePair p;
  EXPECT_FALSE(r.pairer.pop(p)) << "the subordinate capture is usually a few ms behind";
  r.sub(kSubDelay);
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_FALSE(p.alone());
  EXPECT_EQ(r.pairer.counters().skippedPairs, 0u);
}

TEST(CapturePairer, AMasterWhosePartnerIsMissingComesOutAlone) {
  Rig r(newest());
  r.master(0);
  r.master(kPeriod);  // a later master: the first one's subordinate frame is lost
  CapturePair p;
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_TRUE(p.alone());
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 0);
  EXPECT_FALSE(r.pairer.pop(p)) << "the newest master still waits";
  r.sub(2 * kPeriod + kSubDelay);  // a later subordinate: the second master's partner is lost
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_TRUE(p.alone());
  EXPECT_EQ(p.master.capture.deviceTimestampUs, kPeriod);
  EXPECT_EQ(r.pairer.counters().masterAlone, 2u);
  EXPECT_EQ(r.pairer.counters().skippedPairs, 0u);
  r.master(2 * kPeriod);
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_FALSE(p.alone()) << "the later subordinate waited for its own master";
}

TEST(CapturePairer, PopAloneHandsOutTheNewestWaitingMaster) {
  Rig r(newest());
  EXPECT_EQ(r.pairer.waitingMasterHostNs(), 0);
  CapturePair p;
  EXPECT_FALSE(r.pairer.popAlone(p));
  r.master(0);
  PooledCapture c = r.make(r.masterPool, kPeriod);
  c.capture.hostTimestampNs = 123;
  r.pairer.pushMaster(std::move(c));
  EXPECT_EQ(r.pairer.waitingMasterHostNs(), 123);
  // pop() already hands out the older one (a later master is here); popAlone() the newest.
  ASSERT_TRUE(r.pairer.popAlone(p));
  EXPECT_EQ(p.master.capture.deviceTimestampUs, kPeriod);
  EXPECT_EQ(r.pairer.counters().skippedPairs, 1u);
  EXPECT_EQ(r.pairer.held(0), 0u);
}

TEST(CapturePairer, EveryWithMasterAloneKeepsEveryCaptureInOrder) {
  Rig r({30, kSubDelay, 4, PairPolicy::Every, true});
  r.master(0);
  r.master(kPeriod);
  r.sub(kPeriod + kSubDelay);  // the first master's partner is lost
  CapturePair p;
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_TRUE(p.alone());
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 0);
  ASSERT_TRUE(r.pairer.pop(p));
  EXPECT_FALSE(p.alone());
  EXPECT_EQ(p.master.capture.deviceTimestampUs, kPeriod);
  EXPECT_EQ(r.pairer.counters().unmatchedMaster, 0u);
  r.master(2 * kPeriod);
  r.master(3 * kPeriod);
  ASSERT_TRUE(r.pairer.popAlone(p));  // the subordinate's stream ended: every master, in order
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 2 * kPeriod);
  ASSERT_TRUE(r.pairer.popAlone(p));
  EXPECT_EQ(p.master.capture.deviceTimestampUs, 3 * kPeriod);
  EXPECT_EQ(r.pairer.counters().skippedPairs, 0u);
}

// A recording as a source: captures at the given device times, from its own pool.
class ListSource final : public CaptureSource {
 public:
  explicit ListSource(const std::vector<std::int64_t>& times) : m_times(times) {}
  const SourceInfo& info() const noexcept override { return m_info; }
  ReadStatus next(PooledCapture& out) noexcept override {
    if (m_next == m_times.size()) return ReadStatus::EndOfStream;
    out.frame = m_pool.acquire();
    if (!out.frame) return ReadStatus::PoolExhausted;
    out.capture.deviceTimestampUs = m_times[m_next++];
    return ReadStatus::Ok;
  }
  std::size_t drainEvents(std::span<DataEvent>) noexcept override { return 0; }
  SourceCounters counters() const noexcept override { return {}; }
  std::string lastError() const override { return {}; }

 private:
  std::vector<std::int64_t> m_times;
  std::size_t m_next = 0;
  SourceInfo m_info;
  FramePool m_pool{{16, 16, 16}, 8};
};

// Every master time whose subordinate (at +kSubDelay) survived: what any correct pairing forms.
TEST(SourcePairer, PairsEveryCaptureTheRecordingsAllowWhateverTheDrops) {
  core::SplitMix64 rng{5};
  std::vector<std::int64_t> m, s;
  std::size_t expectPairs = 0, expectAlone = 0, subOnly = 0;
  for (int k = 0; k < 600; ++k) {
    const std::int64_t t = 500'000 + k * kPeriod;
    const bool mDrop = rng.uniform() < 0.03, sDrop = rng.uniform() < 0.10;
    if (!mDrop) m.push_back(t);
    if (!sDrop) s.push_back(t + kSubDelay + (k % 3) * 100 - 100);
    expectPairs += !mDrop && !sDrop;
    expectAlone += !mDrop && sDrop;
    subOnly += mDrop && !sDrop;
  }
  // The subordinate's recording runs 20 frames past the master's end.
  for (int k = 600; k < 620; ++k) s.push_back(500'000 + k * kPeriod + kSubDelay);
  subOnly += 20;
  for (const bool alone : {true, false}) {
    ListSource ms(m), ss(s);
    SourcePairer p(ms, ss, {30, kSubDelay, 4, PairPolicy::Every, alone});
    CapturePair pair;
    std::size_t pairs = 0, masters = 0;
    std::int64_t last = 0;
    while (p.next(pair)) {
      ASSERT_GT(pair.master.capture.deviceTimestampUs, last);  // in order
      last = pair.master.capture.deviceTimestampUs;
      ++(pair.alone() ? masters : pairs);
    }
    EXPECT_EQ(pairs, expectPairs);
    EXPECT_EQ(p.counters().pairs, expectPairs);
    EXPECT_EQ(masters, alone ? expectAlone : 0u);
    EXPECT_EQ(p.counters().masterAlone, alone ? expectAlone : 0u);
    EXPECT_EQ(p.counters().unmatchedMaster, alone ? 0u : expectAlone);
    EXPECT_EQ(p.counters().unmatchedSubordinate, subOnly);
    EXPECT_EQ(p.failedDevice(), -1);
  }
  // The old lock-step reading (one capture of each per step) on the same recordings loses pairs
  // once the subordinate is as many frames ahead as the pairer holds: the bug this replaces.
  {
    ListSource ms(m), ss(s);
    CapturePairer lock({30, kSubDelay, 4});
    CapturePair pair;
    std::size_t pairs = 0;
    PooledCapture a, b;
    bool mEnd = false, sEnd = false;
    while (!mEnd || !sEnd) {
      if (!mEnd && !(mEnd = ms.next(a) != ReadStatus::Ok)) lock.pushMaster(std::move(a));
      if (!sEnd && !(sEnd = ss.next(b) != ReadStatus::Ok)) lock.pushSubordinate(std::move(b));
      while (lock.pop(pair)) ++pairs;
    }
    EXPECT_LT(pairs, expectPairs);
  }
}

TEST(SourcePairer, SaysWhatItFormedAndSkipped) {
  PairingCounters c;
  c.pairs = 118;
  c.masterAlone = 7;
  c.unmatchedSubordinate = 2;
  EXPECT_EQ(describePairing(c), "pairs formed 118, master alone 7, subordinate alone 2");
  c.unmatchedMaster = 3;
  EXPECT_EQ(describePairing(c),
            "pairs formed 118, master alone 7, subordinate alone 2 (masters dropped 3)");
  c.unsynced = 36;
  c.resyncs = 1;
  EXPECT_EQ(describePairing(c),
            "pairs formed 118, master alone 7, subordinate alone 2 (masters dropped 3), not one "
            "moment (wired sync) 36, clock re-synchronised 1x");
}

}  // namespace
}  // namespace nasion::hal
