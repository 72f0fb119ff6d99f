// Publishing allocates nothing per sample through operator new: samples are preallocated.
#include <gtest/gtest.h>

#include <chrono>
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
  {
    nasion::test::AllocationScope scope;
    for (int i = 0; i < 500; ++i) {
      pose.captureSequence = static_cast<std::uint64_t>(i);
      trigger.seq = static_cast<std::uint64_t>(i);
      if (!(*pub)->publish(pose).ok() || !(*pub)->publish(trigger).ok() ||
          !(*pub)->publish(status).ok())
        break;
    }
    (void)(*pub)->publish(model);
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ((*pub)->writeFailures(), 0u);
  EXPECT_EQ(pose.seq, 501u);
}

}  // namespace
}  // namespace nasion::comms
