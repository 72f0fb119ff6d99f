#include "nasion/firmware/SyncOutput.hpp"

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

namespace nasion::firmware {
namespace {

// Records every level change with its CLOCK_MONOTONIC time.
class RecordingLine final : public hal::gpio::OutputLine {
 public:
  bool set(bool high) noexcept override {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    std::lock_guard<std::mutex> lock(m);
    changes.push_back({static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec, high});
    level_ = high;
    return true;
  }
  bool level() const noexcept override { return level_; }
  struct Change {
    std::int64_t t;
    bool high;
  };
  std::mutex m;
  std::vector<Change> changes;
  bool level_ = false;
};

TEST(SyncOutput, ThirtyHertzPulsesOfTheConfiguredWidthAndLowWhenStopped) {
  RecordingLine line;
  {
    SyncOutput sync(line, {33'333'333, 100'000, 0}, *board::findBoard("loopback"));
    sync.start();
    std::this_thread::sleep_for(std::chrono::milliseconds(350));
    sync.stop();
    EXPECT_GE(sync.pulses(), 9u);
    std::printf("sync output: %llu pulses, worst edge lateness %.1f us\n",
                static_cast<unsigned long long>(sync.pulses()),
                static_cast<double>(sync.worstLatenessNs()) / 1e3);
  }
  EXPECT_FALSE(line.level());  // left low
  std::vector<std::int64_t> rises, widths;
  for (std::size_t i = 0; i + 1 < line.changes.size(); ++i) {
    if (line.changes[i].high && !line.changes[i + 1].high) {
      rises.push_back(line.changes[i].t);
      widths.push_back(line.changes[i + 1].t - line.changes[i].t);
    }
  }
  ASSERT_GE(rises.size(), 9u);
  // Rising edges are scheduled on absolute times, so single late wake-ups (a loaded machine, no
  // real-time priority here) do not accumulate: the mean period stays at 33.33 ms. Individual
  // periods are a figure, not an assertion (timing is for benchmarks, not unit tests).
  const double mean =
      static_cast<double>(rises.back() - rises.front()) / static_cast<double>(rises.size() - 1);
  EXPECT_NEAR(mean, 33'333'333.0, 0.05 * 33'333'333.0);
  double worst = 0;
  for (std::size_t i = 1; i < rises.size(); ++i) {
    worst = std::max(worst, std::abs(static_cast<double>(rises[i] - rises[i - 1]) - 33'333'333.0));
  }
  std::printf("sync output: mean period %.3f ms, worst period error %.3f ms\n", mean / 1e6,
              worst / 1e6);
  for (std::int64_t w : widths) EXPECT_GT(w, 8'000);  // the Kinect needs more than 8 us
}

}  // namespace
}  // namespace nasion::firmware
