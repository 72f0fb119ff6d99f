// Publishing allocates nothing per sample through operator new: samples are preallocated. Cyclone
// DDS's own write path allocates through malloc (its serialisation buffer: comms/README.md,
// "Allocation"): counted here per write, bounded, and freed at once.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "AllocationCounter.hpp"
#include "nasion/comms/Bus.hpp"

namespace nasion::comms {
namespace {

TEST(PublishAllocation, NoHeapAllocationPerSample) {
  DdsConfig c;
  c.domainId = 71;
  c.cycloneConfig =
      std::string("file://") + NASION_TEST_DATA_DIR + "/../../board/loopback/cyclonedds.xml";
  auto sub = Subscriber::create(c, kAllTopics);
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  auto pub = Publisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error().message;
  for (int i = 0; i < 200 && (*pub)->matchedReaders(Topic::HeadPose) == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  HeadPoseMsg pose;
  pose.valid = true;  // mirrored to ROS too
  TriggerEventMsg trigger;
  DeviceStatusMsg status;
  HeadModelMsg model;
  model.pointCount = 100;
  ASSERT_TRUE((*pub)->publish(pose).ok());  // warm-up
  ASSERT_TRUE((*pub)->publish(trigger).ok());
  ASSERT_TRUE((*pub)->publish(status).ok());
  ASSERT_TRUE((*pub)->publish(model).ok());
  std::uint64_t allocations = 0;
  nasion::test::MallocCounts poses, others;
  {
    nasion::test::AllocationScope scope;
    for (int i = 0; i < 500; ++i) {
      pose.captureSequence = static_cast<std::uint64_t>(i);
      trigger.seq = static_cast<std::uint64_t>(i);
      const nasion::test::MallocCounts c0 = nasion::test::mallocCounts();
      if (!(*pub)->publish(pose).ok()) break;
      const nasion::test::MallocCounts c1 = nasion::test::mallocCounts();
      if (!(*pub)->publish(trigger).ok() || !(*pub)->publish(status).ok()) break;
      const nasion::test::MallocCounts c2 = nasion::test::mallocCounts();
      poses = {poses.malloc + (c1 - c0).malloc, poses.realloc + (c1 - c0).realloc,
               poses.free + (c1 - c0).free};
      others = {others.malloc + (c2 - c1).malloc, others.realloc + (c2 - c1).realloc,
                others.free + (c2 - c1).free};
    }
    (void)(*pub)->publish(model);
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  std::printf(
      "[ figure ] C allocator per write: HeadPose + ROS mirrors %.2f malloc %.2f realloc "
      "%.2f free; TriggerEvent + DeviceStatus %.2f malloc %.2f realloc %.2f free\n",
      static_cast<double>(poses.malloc) / 500, static_cast<double>(poses.realloc) / 500,
      static_cast<double>(poses.free) / 500, static_cast<double>(others.malloc) / 500,
      static_cast<double>(others.realloc) / 500, static_cast<double>(others.free) / 500);
  if (nasion::test::mallocCountingAvailable()) {
    // A valid HeadPose is three writes (HeadPose, rt/nasion/head_pose, rt/tf). Each sample larger
    // than the 256 bytes Cyclone pools (HeadPose, PoseWithCovarianceStamped) is one malloc of
    // 128 bytes grown once by realloc and freed at once; the rest here is the delivery into this
    // process's own readers (their histories), which the appliance does not have. Measured 3.2
    // malloc and 2.0 realloc per pose (the figure above); hil.appliance bounds the appliance's.
    EXPECT_LE(poses.malloc, 4u * 500);
    EXPECT_LE(poses.realloc, 2u * 500 + 10);
  }
  EXPECT_EQ((*pub)->writeFailures(), 0u);
  EXPECT_EQ(pose.seq, 501u);
}

}  // namespace
}  // namespace nasion::comms
