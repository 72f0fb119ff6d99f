// The publish stage on real Cyclone DDS (loopback): each pose goes out as a HeadPose, a state
// change as a DeviceStatus, a CSV row, and to the gpio queue; nothing allocates per pose.
#include "nasion/firmware/PublishStage.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "AllocationCounter.hpp"

namespace nasion::firmware {
namespace {

PoseOut poseAt(std::uint64_t seq, bool transition) {
  PoseOut p;
  p.pose.captureSequence = seq;
  p.pose.deviceTimeUs = static_cast<std::int64_t>(seq) * 33'333;
  p.pose.hostMonotonicNs = monotonicNs();
  p.pose.valid = true;
  p.pose.status = comms::TrackingStatus::Tracking;
  p.pose.ref_T_head = core::Se3(core::Mat3::Identity(), core::Vec3(1, 2, 600));
  p.captureNs = monotonicNs();
  p.state = PipelineState::Tracking;
  p.transition = transition;
  p.reason = transition ? "acquired" : "";
  return p;
}

TEST(PublishStage, EachPoseGoesToDdsTheCsvTheGpioQueueAndTheStatistics) {
  comms::DdsConfig c;
  c.domainId = 73;
  c.cycloneConfig = std::string("file://") + NASION_SOURCE_DIR + "/board/loopback/cyclonedds.xml";
  auto sub = comms::Subscriber::create(
      c, std::vector<comms::Topic>{comms::Topic::HeadPose, comms::Topic::DeviceStatus});
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  auto pub = comms::Publisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error().message;
  for (int i = 0; i < 200 && (*pub)->matchedReaders(comms::Topic::HeadPose) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));

  const std::string csvPath = ::testing::TempDir() + "/nasion-publish-" + std::to_string(getpid());
  std::FILE* csv = std::fopen(csvPath.c_str(), "w");
  ASSERT_NE(csv, nullptr);
  PoseQueue in;
  GpioQueue gpio;
  RunStats stats;
  RunClock clock(false, monotonicNs());
  std::size_t hooked = 0;
  PublishStage stage(in, gpio, **pub, stats, clock, {}, {false, csv},
                     [&](const comms::HeadPoseMsg&, PipelineState) { ++hooked; });
  PoseOut first = poseAt(0, true);
  stage.publish(first);  // the first one may set things up
  std::uint64_t allocations = 0;
  for (std::uint64_t k = 1; k < 40; ++k) {
    PoseOut p = poseAt(k, false);
    test::AllocationScope scope;
    stage.publish(p);
    allocations += scope.count();
  }
  EXPECT_EQ(allocations, 0u) << "publishing a pose allocates nothing";
  std::fclose(csv);

  EXPECT_EQ(stats.poses(), 40u);
  EXPECT_EQ(stats.valid(), 40u);
  EXPECT_EQ(hooked, 40u);
  EXPECT_EQ(gpio.size(), 40u);
  GpioPose g;
  ASSERT_TRUE(gpio.pop(g));
  EXPECT_TRUE(g.valid);
  EXPECT_EQ(g.state, PipelineState::Tracking);

  std::ifstream rows(csvPath);
  std::string line;
  int n = 0;
  while (std::getline(rows, line)) {
    EXPECT_NE(line.find(",TRACKING,"), std::string::npos) << line;
    ++n;
  }
  EXPECT_EQ(n, 40);
  std::remove(csvPath.c_str());

  std::vector<comms::Sample> got(64);
  std::size_t poses = 0, statuses = 0;
  std::uint64_t lastSeq = 0;
  for (int i = 0; i < 50 && (lastSeq < 39 || statuses < 1); ++i) {
    auto t = (*sub)->take(got, 100'000'000);
    ASSERT_TRUE(t.ok());
    for (std::size_t j = 0; j < *t; ++j) {
      if (got[j].topic == comms::Topic::HeadPose) {
        ++poses;
        lastSeq = got[j].pose.captureSequence;
      }
      if (got[j].topic == comms::Topic::DeviceStatus) {
        ++statuses;
        EXPECT_EQ(got[j].status.state, PipelineState::Tracking);
        EXPECT_STREQ(got[j].status.reason, "acquired");
      }
    }
  }
  EXPECT_GE(poses, 1u);
  EXPECT_EQ(lastSeq, 39u) << "the newest pose reaches the reader (HeadPose keeps the latest)";
  EXPECT_EQ(statuses, 1u) << "a DeviceStatus on the state change only";
}

// A source that is only what DeviceStatus reads of it: its device's facts and its health.
class FactsSource final : public hal::CaptureSource {
 public:
  hal::SourceInfo facts;
  hal::SourceHealth state;
  const hal::SourceInfo& info() const noexcept override { return facts; }
  hal::ReadStatus next(hal::PooledCapture&) noexcept override { return hal::ReadStatus::NotReady; }
  std::size_t drainEvents(std::span<hal::DataEvent>) noexcept override { return 0; }
  hal::SourceCounters counters() const noexcept override { return {}; }
  std::string lastError() const override { return {}; }
  hal::SourceHealth health() const noexcept override { return state; }
};

// What DeviceStatus and its rt/diagnostics mirror say of the devices: facts, sync cables, a lost
// camera named in the reason.
TEST(PublishStage, DeviceStatusCarriesTheDevicesFactsAndNamesALostCamera) {
  comms::DdsConfig c;
  c.domainId = 75;
  c.cycloneConfig = std::string("file://") + NASION_SOURCE_DIR + "/board/loopback/cyclonedds.xml";
  auto sub = comms::Subscriber::create(
      c, std::vector<comms::Topic>{comms::Topic::DeviceStatus, comms::Topic::RosDiagnostics});
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  auto pub = comms::Publisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error().message;
  for (int i = 0; i < 200 && (*pub)->matchedReaders(comms::Topic::RosDiagnostics) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  FactsSource src[2];
  src[0].facts.device = {"000111", "1.6.110", "1.6.79"};
  src[0].facts.syncJacks = {true, false, true};  // the master: Sync Out cabled
  src[0].state.temperatureC = 31.5f;
  src[1].facts.device = {"000222", "1.6.111", "1.6.80"};
  src[1].facts.syncJacks = {true, true, false};  // the subordinate: Sync In cabled
  src[1].state.connected = false;                // ... but lost
  src[1].state.losses = 2;
  src[1].state.reopens = 1;
  StatusSources status;
  status.sources[0] = &src[0];
  status.sources[1] = &src[1];
  PoseQueue in;
  GpioQueue gpio;
  RunStats stats;
  RunClock clock(false, monotonicNs());
  PublishStage stage(in, gpio, **pub, stats, clock, status, {});
  PoseOut p = poseAt(0, true);
  p.state = PipelineState::Degraded;
  p.reason = "a camera or a modality is missing or unusable";
  stage.publish(p);

  std::vector<comms::Sample> got(16);
  comms::DeviceStatusMsg ds;
  comms::RosDiagnosticsSample diag;
  bool haveStatus = false, haveDiag = false;
  for (int i = 0; i < 50 && !(haveStatus && haveDiag); ++i) {
    auto t = (*sub)->take(got, 100'000'000);
    ASSERT_TRUE(t.ok());
    for (std::size_t j = 0; j < *t; ++j) {
      if (got[j].topic == comms::Topic::DeviceStatus) ds = got[j].status, haveStatus = true;
      if (got[j].topic == comms::Topic::RosDiagnostics) diag = got[j].diagnostics, haveDiag = true;
    }
  }
  ASSERT_TRUE(haveStatus && haveDiag);
  EXPECT_STREQ(ds.cameras[0].colorFirmware, "1.6.110");
  EXPECT_STREQ(ds.cameras[1].depthFirmware, "1.6.80");
  EXPECT_TRUE(ds.cameras[0].syncJacksKnown);
  EXPECT_TRUE(ds.cameras[0].syncOutCable);
  EXPECT_TRUE(ds.cameras[1].syncInCable);
  EXPECT_FLOAT_EQ(ds.cameras[0].temperatureC, 31.5f);
  EXPECT_TRUE(std::isnan(ds.cameras[1].temperatureC));
  EXPECT_FALSE(ds.cameras[1].connected) << "its source lost it";
  EXPECT_EQ(ds.cameras[1].losses, 2u);
  EXPECT_EQ(ds.cameras[1].reopens, 1u);
  EXPECT_EQ(ds.sync, comms::SyncState::Unknown) << "cabled right, but not both delivering";
  EXPECT_STREQ(ds.reason, "subordinate 000222 lost (unplugged or failing); reopening");

  ASSERT_EQ(diag.statusCount, 3u);
  EXPECT_STREQ(diag.status[0].name, "nasion: pipeline");
  EXPECT_EQ(diag.status[0].level, 1) << "DEGRADED is WARN";
  EXPECT_STREQ(diag.status[2].hardwareId, "000222");
  EXPECT_EQ(diag.status[2].level, 2) << "a lost camera is ERROR";
  EXPECT_EQ(diag.status[1].level, 2) << "a camera that never delivered is not connected either";
  bool sawTemperature = false;
  for (std::size_t k = 0; k < diag.status[1].valueCount; ++k) {
    if (std::string(diag.status[1].values[k].key) == "temperature_c") {
      sawTemperature = true;
      EXPECT_STREQ(diag.status[1].values[k].value, "31.5");
    }
  }
  EXPECT_TRUE(sawTemperature);

  // Cables the wrong way round: the jacks say so.
  src[0].facts.syncJacks = {true, true, false};
  src[1].facts.syncJacks = {true, false, true};
  src[1].state.connected = true;
  PoseOut q = poseAt(1, true);
  stage.publish(q);
  haveStatus = false;
  for (int i = 0; i < 50 && !haveStatus; ++i) {
    auto t = (*sub)->take(got, 100'000'000);
    ASSERT_TRUE(t.ok());
    for (std::size_t j = 0; j < *t; ++j)
      if (got[j].topic == comms::Topic::DeviceStatus) ds = got[j].status, haveStatus = true;
  }
  ASSERT_TRUE(haveStatus);
  EXPECT_EQ(ds.sync, comms::SyncState::RolesWrong);
  EXPECT_STREQ(ds.reason, "acquired");
}

TEST(PublishStage, RunEndsWhenTheProducerIsDoneAndTheQueueEmpty) {
  comms::DdsConfig c;
  c.domainId = 74;
  c.cycloneConfig = std::string("file://") + NASION_SOURCE_DIR + "/board/loopback/cyclonedds.xml";
  auto pub = comms::Publisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error().message;
  PoseQueue in;
  GpioQueue gpio;
  RunStats stats;
  RunClock clock(false, monotonicNs());
  PublishStage stage(in, gpio, **pub, stats, clock, {}, {});
  for (std::uint64_t k = 0; k < 5; ++k) {
    PoseOut p = poseAt(k, false);
    ASSERT_TRUE(in.tryPush(p));
  }
  std::atomic<bool> done{true};
  stage.run(done);
  EXPECT_EQ(stats.poses(), 5u) << "what was queued is drained first";
  EXPECT_TRUE(stage.done());
  EXPECT_GT(stage.heartbeat().beats(), 0u);
}

}  // namespace
}  // namespace nasion::firmware
