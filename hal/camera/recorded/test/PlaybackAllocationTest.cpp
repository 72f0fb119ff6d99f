// Playback allocates nothing per capture: every operator new after the first capture is counted.
#include <gtest/gtest.h>

#include <vector>

#include "AllocationCounter.hpp"
#include "RecordingFixture.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"

namespace nasion::hal {
namespace {

TEST(PlaybackAllocation, NoHeapAllocationPerCapture) {
  DeviceConfig c;
  c.colorResolution = ColorResolution::R720p;
  c.imuEnabled = true;
  c.depthDelayOffColorUs = -80;
  const std::string path = test::tempPath("alloc.mkv");
  test::writeRecording(path, c, {.captures = 60, .imuPerCapture = 3});
  auto src = RecordedSource::open(path);
  ASSERT_TRUE(src.ok()) << src.error().message;
  std::vector<DataEvent> events(256);
  PooledCapture pc;
  ASSERT_EQ((*src)->next(pc), ReadStatus::Ok);  // warm-up: the first capture
  (*src)->drainEvents(events);
  pc.frame.reset();

  int captures = 0;
  std::size_t drained = 0;
  std::uint64_t allocations = 0;
  {
    nasion::test::AllocationScope scope;
    for (int pass = 0; pass < 2; ++pass) {  // a second pass after rewind(), as a looping replay
      while ((*src)->next(pc) == ReadStatus::Ok) {
        ++captures;
        drained += (*src)->drainEvents(events);
        pc.frame.reset();
      }
      (*src)->rewind();
    }
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(captures, 59 + 60);
  EXPECT_GE(drained, 100u);
  // The counter is live: an allocation is seen.
  nasion::test::AllocationScope check;
  auto* p = new int(3);
  EXPECT_EQ(check.count(), 1u);
  delete p;
}

}  // namespace
}  // namespace nasion::hal
