#include "nasion/firmware/PairingStage.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "nasion/firmware/CaptureStage.hpp"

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

constexpr hal::FrameSizes kTinyFrames{16, 16, 16};

// A device that gives `count` captures at 30 Hz from a pool of 12 buffers, as the appliance's
// (a test double of a recording: the master's cut short).
class CountingSource final : public hal::CaptureSource {
 public:
  CountingSource(int count, std::int64_t delayUs) : m_count(count), m_delayUs(delayUs) {}
  const hal::SourceInfo& info() const noexcept override { return m_info; }
  hal::ReadStatus next(hal::PooledCapture& out) noexcept override {
    if (m_next == m_count) return hal::ReadStatus::EndOfStream;
    out.frame = m_pool.acquire();
    if (!out.frame) return hal::ReadStatus::PoolExhausted;
    out.capture.deviceTimestampUs = 1'000'000 + m_next * kPeriod + m_delayUs;
    ++m_next;
    return hal::ReadStatus::Ok;
  }
  std::size_t drainEvents(std::span<hal::DataEvent>) noexcept override { return 0; }
  hal::SourceCounters counters() const noexcept override { return {}; }
  std::string lastError() const override { return {}; }

 private:
  int m_count, m_next = 0;
  std::int64_t m_delayUs;
  hal::FramePool m_pool{kTinyFrames, 12};
  hal::SourceInfo m_info;
};

// A master recording shorter than the subordinate once hung `nasion run --fast`: the pairer held
// subordinate captures no master would pair, so the subordinate's queue filled, its capture stage
// waited for room for ever and its stream never ended; the track stage idled with heartbeats.
// When the master's stream has ended and nothing of it is held, the stream has ended.
TEST(PairingStage, FastEndsWhenTheMasterEndsBeforeTheSubordinate) {
  CountingSource master(3, 0), subordinate(60, kDelay);
  CaptureQueue q[2];
  RunClock clock(true, monotonicNs());
  const CaptureStageConfig fast{true, true, 0};
  CaptureStage stages[2] = {{master, q[0], clock, fast}, {subordinate, q[1], clock, fast}};
  // The appliance's split of its 12 buffers: 8 queued, 2 in flight, 2 held by the pairer.
  PairingStage pairing(q[0], q[1], stages[0].heartbeat(), stages[1].heartbeat(),
                       {30, kDelay, true, 2});
  std::atomic<bool> stop{false};
  std::thread threads[2] = {std::thread([&] { stages[0].run(stop); }),
                            std::thread([&] { stages[1].run(stop); })};
  int work = 0;
  PairingOutcome o = PairingOutcome::Idle;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (o != PairingOutcome::Ended && std::chrono::steady_clock::now() < deadline) {
    hal::CapturePair p;
    o = pairing.next(p, monotonicNs());
    if (o == PairingOutcome::Work) ++work;
    if (o == PairingOutcome::Idle) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  stop.store(true);
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(o, PairingOutcome::Ended)
      << "the stream did not end within 5 s (" << work << " pieces of work)";
  EXPECT_EQ(work, 3);
  EXPECT_EQ(pairing.counters().pairs, 3u);
}

}  // namespace
}  // namespace nasion::firmware
