// A stand-in for the box on DDS, for the integration tests: publishes known samples of every
// topic through the real comms::Publisher. Scenarios:
//   topics  HeadModel + DeviceStatus (transient local), then 10 HeadPoses and 5 TriggerEvents
//   burst   1000 TriggerEvents at 1 kHz
//   late    HeadModel + DeviceStatus, then stays up for --seconds
//   live    HeadPoses at 30 Hz until killed
// usage: test_publisher SCENARIO CONFIG_XML DOMAIN [--seconds S]
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "nasion/comms/Bus.hpp"

using namespace nasion::comms;  // NOLINT(google-build-using-namespace)
using nasion::core::Quat;
using nasion::core::Se3;
using nasion::core::Vec3;

namespace {

std::int64_t now(clockid_t c) {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool waitForReaders(Publisher& p, Topic t, int seconds) {
  for (int i = 0; i < seconds * 100; ++i) {
    if (p.matchedReaders(t) > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

HeadPoseMsg pose(int k) {
  HeadPoseMsg m;
  m.captureSequence = static_cast<std::uint64_t>(k);
  m.deviceTimeUs = 1'000'000 + k * 33'333;
  m.hostMonotonicNs = now(CLOCK_MONOTONIC);
  m.hostWallNs = now(CLOCK_REALTIME);
  m.valid = k % 5 != 4;  // every fifth pose invalid
  m.status = m.valid ? TrackingStatus::Tracking : TrackingStatus::Lost;
  m.method = TrackingMethod::Fused;
  m.ref_T_head = Se3(nasion::core::expSo3(Vec3(0, 0.01 * k, 0)), Vec3(10.0 + k, -5.0, 700.0));
  for (int i = 0; i < 6; ++i) m.covariance(i, i) = i < 3 ? 0.25 : 1e-5;
  m.landmarkRmsPx = 1.5f;
  m.icpRmsMm = 0.8f;
  m.inlierRatio = 0.95f;
  m.latencyMs = 7.5f;
  return m;
}

void model(Publisher& p) {
  static HeadModelMsg m;
  setText(m.subjectId, "synthetic-07");
  m.pointCount = 3;
  setText(m.points[0].name, "nasion");
  setText(m.points[1].name, "Cz");
  m.points[1].pMm = Vec3(0, -95, 120);
  setText(m.points[2].name, "lm_30");
  m.points[2].pMm = Vec3(0, 25, -45);
  (void)p.publish(m);
}

void status(Publisher& p) {
  DeviceStatusMsg m;
  setText(m.cameras[0].serial, "000123412312");
  m.cameras[0].connected = true;
  m.cameras[0].usbSpeedMbps = 5000;
  m.cameras[0].fps = 30;
  setText(m.cameras[1].serial, "000456712712");
  m.cameras[1].role = CameraRole::Subordinate;
  m.cameras[1].connected = true;
  m.cameras[1].usbSpeedMbps = 5000;
  m.cameras[1].fps = 30;
  m.cameras[1].drops = 2;
  m.sync = SyncState::Ok;
  m.state = PipelineState::Tracking;
  setText(m.reason, "test publisher");
  (void)p.publish(m);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s SCENARIO CONFIG_XML DOMAIN [--seconds S]\n", argv[0]);
    return 2;
  }
  const std::string scenario = argv[1];
  DdsConfig c;
  c.cycloneConfig = std::string("file://") + argv[2];
  c.domainId = static_cast<std::uint32_t>(std::strtoul(argv[3], nullptr, 10));
  const double seconds = argc > 5 ? std::strtod(argv[5], nullptr) : 5.0;
  auto pub = Publisher::create(c);
  if (!pub.ok()) {
    std::fprintf(stderr, "test_publisher: %s\n", pub.error().message.c_str());
    return 1;
  }
  Publisher& p = **pub;
  if (scenario == "topics") {
    model(p);
    status(p);
    if (!waitForReaders(p, Topic::HeadPose, 10) || !waitForReaders(p, Topic::TriggerEvent, 10))
      return 3;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the echo match every topic
    for (int k = 0; k < 10; ++k) {
      HeadPoseMsg m = pose(k);
      (void)p.publish(m);
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
    }
    for (int k = 0; k < 5; ++k) {
      TriggerEventMsg t;
      t.seq = static_cast<std::uint64_t>(k + 1);
      t.kernelMonotonicNs = now(CLOCK_MONOTONIC);
      t.poseValid = true;
      t.poseAgeMs = 12.5f;
      t.status = TrackingStatus::Tracking;
      t.ref_T_head = pose(k).ref_T_head;
      (void)p.publish(t);
    }
    std::this_thread::sleep_for(std::chrono::seconds(1));
  } else if (scenario == "poses" || scenario == "ros-poses") {
    // 30 HeadPoses at 30 Hz, for a subscriber of that topic only (or of its ROS 2 mirror).
    if (!waitForReaders(p, scenario == "poses" ? Topic::HeadPose : Topic::RosHeadPose, 10))
      return 3;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    for (int k = 0; k < 30; ++k) {
      HeadPoseMsg m = pose(k);
      (void)p.publish(m);
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
    }
  } else if (scenario == "burst") {
    if (!waitForReaders(p, Topic::TriggerEvent, 10)) return 3;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    auto next = std::chrono::steady_clock::now();
    for (int k = 1; k <= 1000; ++k) {
      TriggerEventMsg t;
      t.seq = static_cast<std::uint64_t>(k);
      t.kernelMonotonicNs = now(CLOCK_MONOTONIC);
      if (auto s = p.publish(t); !s.ok())
        std::fprintf(stderr, "test_publisher: %s\n", s.error().message.c_str());
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
    }
    std::this_thread::sleep_for(std::chrono::seconds(2));  // reliable: let repairs finish
  } else if (scenario == "late") {
    model(p);
    status(p);
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  } else if (scenario == "live") {
    for (int k = 0;; ++k) {
      HeadPoseMsg m = pose(k);
      (void)p.publish(m);
      std::this_thread::sleep_for(std::chrono::milliseconds(33));
    }
  } else {
    std::fprintf(stderr, "test_publisher: unknown scenario %s\n", scenario.c_str());
    return 2;
  }
  return p.writeFailures() == 0 ? 0 : 4;
}
