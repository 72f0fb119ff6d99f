// A capture stage over a real recording (a tiny Azure Kinect .mkv with a TMS trigger track): every
// capture reaches the queue in order with its host time, and every trigger edge reaches the
// trigger line's edge sink.
#include "nasion/firmware/CaptureStage.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <thread>
#include <vector>

#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/hal/camera/TriggerTrack.hpp"
#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

const std::string kRecording = std::string(NASION_TEST_DATA_DIR) + "/mkv/color-imu-trigger.mkv";

std::unique_ptr<hal::CaptureSource> open() {
  hal::SourceSpec spec;
  spec.path = kRecording;
  spec.poolDepth = 12;
  auto s = hal::openCaptureSource(spec);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return s.ok() ? std::move(s.value()) : nullptr;
}

// What the recording holds, read directly.
struct Contents {
  std::vector<std::int64_t> captures;
  std::size_t triggerEdges = 0;
};
Contents contents() {
  Contents c;
  auto s = open();
  hal::PooledCapture pc;
  hal::DataEvent ev[64];
  for (bool more = true; s && more;) {
    more = s->next(pc) == hal::ReadStatus::Ok;
    if (more) c.captures.push_back(pc.capture.deviceTimestampUs);
    for (std::size_t n; (n = s->drainEvents(ev)) > 0;) {
      for (std::size_t i = 0; i < n; ++i) {
        hal::TriggerRecord r;
        if (hal::decodeTrigger({ev[i].payload, ev[i].size}, r)) ++c.triggerEdges;
      }
    }
  }
  return c;
}

// A device that gives `count` captures at 30 Hz and a rising and a falling trigger edge 5 ms into
// every third frame (a test double of a camera, which this machine does not have).
class TriggeringSource final : public hal::CaptureSource {
 public:
  explicit TriggeringSource(int count) : m_count(count) {}
  const hal::SourceInfo& info() const noexcept override { return m_info; }
  hal::ReadStatus next(hal::PooledCapture& out) noexcept override {
    if (m_next == m_count) return hal::ReadStatus::EndOfStream;
    out.frame = m_pool.acquire();
    if (!out.frame) return hal::ReadStatus::PoolExhausted;
    out.capture.deviceTimestampUs = 1'000'000 + m_next * 33'333;
    if (m_next % 3 == 0) {
      for (std::uint8_t edge : {std::uint8_t{1}, std::uint8_t{2}}) {
        hal::DataEvent& e = m_events[m_pending++];
        e.deviceTimestampUs = out.capture.deviceTimestampUs + 5000 + edge * 100;
        const auto b = hal::encodeTrigger({static_cast<std::uint32_t>(m_next), edge, 0});
        e.size = static_cast<std::uint8_t>(b.size());
        std::copy(b.begin(), b.end(), e.payload);
      }
    }
    ++m_next;
    return hal::ReadStatus::Ok;
  }
  std::size_t drainEvents(std::span<hal::DataEvent> out) noexcept override {
    const std::size_t n = std::min(out.size(), m_pending);
    std::copy(m_events, m_events + n, out.begin());
    std::copy(m_events + n, m_events + m_pending, m_events);
    m_pending -= n;
    return n;
  }
  hal::SourceCounters counters() const noexcept override { return {}; }
  std::string lastError() const override { return {}; }

 private:
  int m_count, m_next = 0;
  hal::FramePool m_pool{{16, 16, 16}, 12};
  hal::SourceInfo m_info;
  hal::DataEvent m_events[16];
  std::size_t m_pending = 0;
};

TEST(CaptureStage, EveryTriggerEdgeReachesTheLineAtItsHostTime) {
  TriggeringSource source(30);
  CaptureQueue q;
  const std::int64_t start = monotonicNs();
  RunClock clock(true, start);
  hal::gpio::SimInput line;
  CaptureStage stage(source, q, clock, {true, true, 0}, &line);
  std::atomic<bool> stop{false};
  std::thread t([&] { stage.run(stop); });
  hal::PooledCapture pc;
  int captures = 0;
  while (!stage.done() || q.size() > 0) {
    if (q.pop(pc)) {
      ++captures;
      pc.frame.reset();
    }
  }
  t.join();
  EXPECT_EQ(captures, 30);
  EXPECT_EQ(stage.edgesForwarded(), 20u);
  hal::gpio::EdgeEvent e[32];
  ASSERT_EQ(line.read(e), 20u);
  // As fast as possible, device time is laid on the host clock from the start.
  EXPECT_EQ(e[0].kernelNs, start + 5100 * 1000);
  EXPECT_TRUE(e[0].rising);
  EXPECT_FALSE(e[1].rising);
  EXPECT_EQ(e[2].kernelNs, start + (3 * 33'333 + 5100) * 1000);
}

TEST(CaptureStage, AFastReplayHandsOverEveryCaptureOfARecording) {
  const Contents want = contents();
  ASSERT_GT(want.captures.size(), 1u);
  auto source = open();
  ASSERT_NE(source, nullptr);
  CaptureQueue q;
  RunClock clock(true, monotonicNs());
  hal::gpio::SimInput line;
  CaptureStage stage(*source, q, clock, {true, true, 0}, &line);
  std::atomic<bool> stop{false};
  std::vector<std::int64_t> got;
  std::thread t([&] { stage.run(stop); });
  hal::PooledCapture pc;
  while (!stage.done() || q.size() > 0) {
    if (q.pop(pc)) {
      got.push_back(pc.capture.deviceTimestampUs);
      EXPECT_GT(pc.capture.hostTimestampNs, 0);
      pc.frame.reset();
    } else {
      std::this_thread::yield();
    }
  }
  t.join();
  EXPECT_EQ(got, want.captures);
  EXPECT_EQ(stage.drops(), 0u);
  EXPECT_EQ(stage.edgesForwarded(), want.triggerEdges);
  EXPECT_GT(stage.heartbeat().beats(), 0u);
}

TEST(CaptureStage, APacedReplayDropsAndCountsWhatTheTrackerDoesNotTake) {
  const Contents want = contents();
  auto source = open();
  ASSERT_NE(source, nullptr);
  SpscQueue<hal::PooledCapture, 8> q;
  RunClock clock(false, monotonicNs() - 3'600'000'000'000);  // long past due: no waiting
  CaptureStage stage(*source, q, clock, {true, false, 0});
  std::atomic<bool> stop{false};
  stage.run(stop);  // nobody takes from the queue
  EXPECT_TRUE(stage.done());
  const std::size_t queued = q.size();
  EXPECT_EQ(queued, std::min<std::size_t>(want.captures.size(), CaptureQueue::capacity()));
  EXPECT_EQ(stage.drops(), want.captures.size() - queued);
}

}  // namespace
}  // namespace nasion::firmware
