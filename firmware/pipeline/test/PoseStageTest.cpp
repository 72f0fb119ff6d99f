// The pose stage with the real TrackStage (tracker, dlib, a PHM, two calibrations from the test
// data) on captures whose images are missing: every piece of work becomes one pose, in order, not
// valid; a full pose queue is counted; the thread body ends when both streams have.
#include "nasion/firmware/PoseStage.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Rig.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::firmware {
namespace {

std::string read(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct Rig {
  Rig() {
    const std::string d = NASION_TEST_DATA_DIR;
    core::DeviceCalibration cal[2] = {
        core::parseK4aCalibration(read(d + "/calibration/k4a-device-a.json"), "a").value(),
        core::parseK4aCalibration(read(d + "/calibration/k4a-device-b.json"), "b").value()};
    auto rig = core::loadRig(d + "/rig/rig-example.json");
    auto phm = phm::loadPhm(d + "/phm/small-head.phm");
    EXPECT_TRUE(rig.ok() && phm.ok());
    detector = std::move(landmarks::Detector::create(landmarks::kDefaultModel, "").value());
    const std::string sources[2] = {"a", "b"};
    auto views =
        rigViews(cal, *rig, core::ColorResolution::R720p, core::DepthMode::NfovUnbinned, sources);
    EXPECT_TRUE(views.ok());
    track = std::make_unique<TrackStage>(track::TrackerConfig{}, views.value(), *phm, *detector);
    pose = std::make_unique<PoseStage>(pairing, *track, states, out, stats,
                                       PoseStageConfig{track::Method::Fused, 0});
    states.devicesFound();
    states.devicesReady();
  }
  void push(int d, std::int64_t tUs) {
    hal::PooledCapture c;
    c.frame = pools[d].acquire();
    c.capture.deviceTimestampUs = tUs + (d == 1 ? 160 : 0);
    c.capture.hostTimestampNs = monotonicNs();
    ASSERT_TRUE(q[d].tryPush(c));
  }
  hal::FramePool pools[2] = {{{16, 16, 16}, 12}, {{16, 16, 16}, 12}};
  CaptureQueue q[2];
  Heartbeat captures[2];
  PairingStage pairing{q[0], q[1], captures[0], captures[1], {30, 160, true, 2}};
  std::unique_ptr<landmarks::Detector> detector;
  std::unique_ptr<TrackStage> track;
  StateMachine states;
  PoseQueue out;
  RunStats stats;
  std::unique_ptr<PoseStage> pose;
};

TEST(PoseStage, EveryPairBecomesOnePoseInOrderAndTheThreadEndsWithTheStreams) {
  Rig r;
  for (int k = 0; k < 6; ++k) {
    r.push(0, k * 33'333);
    r.push(1, k * 33'333);
  }
  r.captures[0].finish();
  r.captures[1].finish();
  std::atomic<bool> stop{false};
  r.pose->run(stop);  // returns: both streams ended and everything was handed out
  EXPECT_TRUE(r.pose->done());
  ASSERT_EQ(r.out.size(), 6u);
  PoseOut p;
  for (std::uint64_t k = 0; k < 6; ++k) {
    ASSERT_TRUE(r.out.pop(p));
    EXPECT_EQ(p.pose.captureSequence, k);
    EXPECT_EQ(p.pose.deviceTimeUs, static_cast<std::int64_t>(k) * 33'333);
    EXPECT_FALSE(p.pose.valid) << "no images: never a valid pose";
    EXPECT_EQ(p.pose.method, comms::TrackingMethod::Fused);
    EXPECT_EQ(p.state, PipelineState::Acquire);
    EXPECT_EQ(p.pose.status, comms::TrackingStatus::Init);
    EXPECT_GE(p.captureNs, p.pose.hostMonotonicNs) << "latency runs from the complete pair";
  }
  EXPECT_EQ(r.pools[0].inUse(), 0u) << "every capture went back to its pool";
  EXPECT_EQ(r.pools[1].inUse(), 0u);
}

TEST(PoseStage, AFullPoseQueueIsCountedNotWaitedFor) {
  Rig r;
  for (std::size_t k = 0; k < PoseQueue::capacity() + 3; ++k) {
    hal::CapturePair work;
    work.master.frame = r.pools[0].acquire();
    work.master.capture.deviceTimestampUs = static_cast<std::int64_t>(k) * 33'333;
    r.pose->process(work);
  }
  EXPECT_EQ(r.out.size(), PoseQueue::capacity());
  EXPECT_EQ(r.pose->counters().publishDrops, 3u);
}

TEST(PoseStage, StatusNamesWhatADegradedPoseLacks) {
  EXPECT_EQ(statusFor(PipelineState::Degraded, track::kLandmarksUnusable),
            comms::TrackingStatus::DegradedDepthOnly);
  EXPECT_EQ(statusFor(PipelineState::Degraded, track::kSubordinateColorMissing),
            comms::TrackingStatus::DegradedMonocular);
  EXPECT_EQ(statusFor(PipelineState::Degraded, 0), comms::TrackingStatus::DegradedStereoOnly);
  EXPECT_EQ(statusFor(PipelineState::Degraded, track::kDepthOutOfRange),
            comms::TrackingStatus::DegradedStereoOnly);
  EXPECT_EQ(statusFor(PipelineState::Coasting, 0), comms::TrackingStatus::Coasting);
  EXPECT_EQ(statusFor(PipelineState::Degraded, track::kCalibrationSuspect),
            comms::TrackingStatus::CalibrationSuspect);
  EXPECT_EQ(
      statusFor(PipelineState::Degraded, track::kCalibrationSuspect | track::kLandmarksUnusable),
      comms::TrackingStatus::CalibrationSuspect);
  EXPECT_EQ(statusFor(PipelineState::Fault, track::kCalibrationSuspect),
            comms::TrackingStatus::Fault);
  EXPECT_STREQ(comms::toString(comms::TrackingStatus::CalibrationSuspect), "CALIBRATION_SUSPECT");
  EXPECT_EQ(methodFor(track::Method::DepthPhm), comms::TrackingMethod::Depth);
}

// A calibration whose sensor size is not the Kinect's has no intrinsics for the recorded modes:
// rigViews once called .value() on that error and `nasion run` died of std::bad_variant_access.
TEST(TrackStage, ACalibrationWithoutTheModesIntrinsicsIsAnErrorNamingTheFileAndField) {
  const std::string d = NASION_TEST_DATA_DIR;
  core::DeviceCalibration cal[2] = {
      core::parseK4aCalibration(read(d + "/calibration/k4a-device-a.json"), "a").value(),
      core::parseK4aCalibration(read(d + "/calibration/k4a-device-b.json"), "b").value()};
  const auto rig = core::loadRig(d + "/rig/rig-example.json");
  ASSERT_TRUE(rig.ok());
  const std::string sources[2] = {"s/master.mkv", "s/subordinate.mkv"};
  ASSERT_TRUE(
      rigViews(cal, *rig, core::ColorResolution::R720p, core::DepthMode::NfovUnbinned, sources)
          .ok());
  cal[1].depth.normalized.width = 640;
  cal[1].depth.normalized.height = 576;
  const auto depth =
      rigViews(cal, *rig, core::ColorResolution::R720p, core::DepthMode::NfovUnbinned, sources);
  ASSERT_FALSE(depth.ok());
  EXPECT_EQ(depth.error().message,
            "s/subordinate.mkv: calibration: depth camera: SensorWidth x SensorHeight is 640x576, "
            "expected 1024x1024");
  cal[0].color.normalized.width = 1000;
  cal[0].color.normalized.height = 1000;
  const auto color =
      rigViews(cal, *rig, core::ColorResolution::R720p, core::DepthMode::NfovUnbinned, sources);
  ASSERT_FALSE(color.ok());
  EXPECT_NE(color.error().message.find("s/master.mkv: calibration: color camera: SensorWidth x "
                                       "SensorHeight is 1000x1000"),
            std::string::npos)
      << color.error().message;
}

}  // namespace
}  // namespace nasion::firmware
