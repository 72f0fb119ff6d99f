#include "nasion/firmware/LoopingSource.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace nasion::firmware {
namespace {

constexpr std::int64_t kPeriod = 33'333;
constexpr hal::FrameSizes kTinyFrames{16, 16, 16};

// A recording of `count` captures at 30 Hz from device time t0, with one trigger event at the
// time of its last capture; it can rewind (as RecordedSource does) or not (as a live device).
class ScriptedSource final : public hal::CaptureSource {
 public:
  ScriptedSource(int count, std::int64_t t0, bool canRewind)
      : m_count(count), m_t0(t0), m_canRewind(canRewind) {
    m_info.config.fps = 30;
  }
  const hal::SourceInfo& info() const noexcept override { return m_info; }
  hal::ReadStatus next(hal::PooledCapture& out) noexcept override {
    if (m_next == m_count) return hal::ReadStatus::EndOfStream;
    out.frame = m_pool.acquire();
    out.capture.deviceTimestampUs = m_t0 + m_next * kPeriod;
    out.capture.sequence = m_sequence++;
    if (++m_next == m_count) m_event = true;  // read with the last capture
    return hal::ReadStatus::Ok;
  }
  std::size_t drainEvents(std::span<hal::DataEvent> out) noexcept override {
    if (!m_event || out.empty()) return 0;
    m_event = false;
    out[0].track = 0;
    out[0].deviceTimestampUs = m_t0 + (m_count - 1) * kPeriod;
    return 1;
  }
  hal::SourceCounters counters() const noexcept override { return {}; }
  std::string lastError() const override { return {}; }
  bool rewind() noexcept override {
    if (!m_canRewind) return false;
    m_next = 0;
    return true;
  }

 private:
  int m_count, m_next = 0;
  std::int64_t m_t0;
  bool m_canRewind, m_event = false;
  std::uint64_t m_sequence = 0;
  hal::FramePool m_pool{kTinyFrames, 4};
  hal::SourceInfo m_info;
};

TEST(LoopingSource, EachPassComesLaterByOnePeriodAndTheSequenceGoesOn) {
  LoopPeriod period;
  LoopingSource s(std::make_unique<ScriptedSource>(10, 5'000'000, true), period);
  std::vector<std::int64_t> t;
  std::vector<std::uint64_t> seq;
  for (int k = 0; k < 25; ++k) {
    hal::PooledCapture c;
    ASSERT_EQ(s.next(c), hal::ReadStatus::Ok) << k;
    t.push_back(c.capture.deviceTimestampUs);
    seq.push_back(c.capture.sequence);
  }
  EXPECT_EQ(s.loops(), 2u);
  // 10 captures span 9 periods; a pass is those, one spare frame and the next pass's first.
  EXPECT_EQ(period.us.load(), 11 * kPeriod);
  EXPECT_EQ(t[10], t[0] + period.us.load());
  EXPECT_EQ(t[24], t[4] + 2 * period.us.load());
  for (std::size_t k = 1; k < t.size(); ++k) {
    EXPECT_GT(t[k], t[k - 1]) << k;
    EXPECT_EQ(seq[k], seq[k - 1] + 1) << k;
  }
}

TEST(LoopingSource, AnEventOfTheEndingPassKeepsItsTime) {
  LoopPeriod period;
  LoopingSource s(std::make_unique<ScriptedSource>(4, 0, true), period);
  hal::PooledCapture c;
  for (int k = 0; k < 5; ++k) ASSERT_EQ(s.next(c), hal::ReadStatus::Ok);  // past the end
  hal::DataEvent e[4];
  ASSERT_EQ(s.drainEvents(e), 1u);
  EXPECT_EQ(e[0].deviceTimestampUs, 3 * kPeriod) << "the first pass's event, not shifted";
  for (int k = 0; k < 3; ++k) ASSERT_EQ(s.next(c), hal::ReadStatus::Ok);
  ASSERT_EQ(s.drainEvents(e), 1u);
  EXPECT_EQ(e[0].deviceTimestampUs, 3 * kPeriod + period.us.load()) << "the second pass's";
}

TEST(LoopingSource, TwoDevicesShareThePeriodAndKeepTheirSkew) {
  LoopPeriod period;
  LoopingSource master(std::make_unique<ScriptedSource>(30, 0, true), period);
  LoopingSource sub(std::make_unique<ScriptedSource>(30, 160, true), period);
  hal::PooledCapture a, b;
  for (int k = 0; k < 95; ++k) {
    ASSERT_EQ(master.next(a), hal::ReadStatus::Ok);
    ASSERT_EQ(sub.next(b), hal::ReadStatus::Ok);
    EXPECT_EQ(b.capture.deviceTimestampUs - a.capture.deviceTimestampUs, 160) << k;
  }
}

TEST(LoopingSource, ASourceThatCannotRewindEnds) {
  LoopPeriod period;
  LoopingSource s(std::make_unique<ScriptedSource>(3, 0, false), period);
  hal::PooledCapture c;
  for (int k = 0; k < 3; ++k) ASSERT_EQ(s.next(c), hal::ReadStatus::Ok);
  EXPECT_EQ(s.next(c), hal::ReadStatus::EndOfStream);
  EXPECT_EQ(s.loops(), 0u);
}

}  // namespace
}  // namespace nasion::firmware
