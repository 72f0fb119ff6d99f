// The live backend (hal/camera/k4a) against libk4a_double.so over a small recorded session:
// loading libk4a, opening by serial, the SDK's refusals, the wired-sync start order, pacing and
// timestamps, timeouts.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "TinySession.hpp"
#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/hal/camera/k4a/K4aSource.hpp"

namespace nasion::hal {
namespace {

using test::kFirstUs;
using test::kMasterSerial;
using test::kSubordinateSerial;

const std::string& sessionDir() {
  static const std::string dir = [] {
    std::string d = ::testing::TempDir() + "/nasion-k4a-double-unit";
    mkdir(d.c_str(), 0755);
    EXPECT_TRUE(test::writeTinySession(d, 45));
    return d;
  }();
  return dir;
}

class DoubleEnv : public ::testing::Environment {
 public:
  void SetUp() override {
    setenv("K4A_DOUBLE_DEVICES", sessionDir().c_str(), 1);
    setenv("NASION_K4A_LIBRARY", NASION_K4A_DOUBLE, 1);
    const std::string log = sessionDir() + "/double.log";
    std::remove(log.c_str());
    setenv("K4A_DOUBLE_LOG", log.c_str(), 1);
  }
};
const auto* const g_env = ::testing::AddGlobalTestEnvironment(new DoubleEnv);

K4aSourceOptions options(bool master) {
  K4aSourceOptions o;
  o.serial = master ? kMasterSerial : kSubordinateSerial;
  o.config = test::tinyConfig(master);
  o.poolDepth = 4;
  return o;
}

TEST(K4aLibrary, ALibraryWithoutTheFunctionsIsRefusedNamingTheFirstMissing) {
  core::Status s = K4aSource::probeLibrary("libm.so.6");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("lacks k4a_device_get_installed_count"), std::string::npos)
      << s.error().message;
  s = K4aSource::probeLibrary("/nonexistent/libk4a.so");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("/nonexistent/libk4a.so"), std::string::npos);
  EXPECT_TRUE(K4aSource::probeLibrary(NASION_K4A_DOUBLE).ok());
}

TEST(K4aSource, OpensBySerialWithTheDevicesCalibrationAndFirmware) {
  ASSERT_TRUE(liveCapturesAvailable()) << liveCapturesStatus().error().message;
  K4aSourceOptions o = options(false);
  o.config.syncMode = WiredSyncMode::Standalone;  // not started: a wrong mode is refused below
  o.config.fps = 15;
  auto refused = K4aSource::open(o);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("refused to start"), std::string::npos)
      << refused.error().message;
  EXPECT_NE(refused.error().message.find(kSubordinateSerial), std::string::npos);

  auto s = K4aSource::open(options(false));
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ((*s)->info().device.serial, kSubordinateSerial);
  EXPECT_EQ((*s)->info().device.colorFirmware, "1.6.110");
  EXPECT_EQ((*s)->info().device.depthFirmware, "1.6.79");
  EXPECT_EQ((*s)->info().calibrationJson,
            test::readText(std::string(NASION_TEST_DATA_DIR) + "/calibration/k4a-device-b.json"));
  EXPECT_TRUE((*s)->syncInConnected());
  EXPECT_FALSE((*s)->syncOutConnected());

  auto missing = K4aSource::open({.serial = "999", .config = test::tinyConfig(true)});
  ASSERT_FALSE(missing.ok());
  // The subordinate is open in this process, so only the master is listed as seen.
  EXPECT_NE(missing.error().message.find("with serial 999"), std::string::npos)
      << missing.error().message;
  EXPECT_NE(missing.error().message.find(kMasterSerial), std::string::npos)
      << missing.error().message;
}

TEST(K4aSource, ASubordinateWithoutItsMasterTimesOut) {
  auto sub = K4aSource::open(options(false));
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  PooledCapture c;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ((*sub)->next(c), ReadStatus::NotReady);
  const double waitedMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waitedMs, 190.0);
  EXPECT_LT(waitedMs, 1000.0);
  EXPECT_NE((*sub)->lastError().find("timeout"), std::string::npos);
  EXPECT_EQ((*sub)->health().timeouts, 1u);
  EXPECT_TRUE((*sub)->health().connected) << "a timeout is not a loss";
}

TEST(K4aSource, TheSyncPairDeliversTheRecordingsTimestampsAtRealTimePace) {
  K4aSourceOptions so = options(false);
  so.config.subordinateDelayOffMasterUs = 200;  // not the recorded 160: timestamps follow it
  auto sub = K4aSource::open(so);
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  auto master = K4aSource::open(options(true));
  ASSERT_TRUE(master.ok()) << master.error().message;
  PooledCapture m, s;
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kFrames = 30;
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_EQ((*master)->next(m), ReadStatus::Ok) << i << ": " << (*master)->lastError();
    ASSERT_EQ((*sub)->next(s), ReadStatus::Ok) << i << ": " << (*sub)->lastError();
    EXPECT_EQ(m.capture.deviceTimestampUs, kFirstUs + std::int64_t{i} * 33'333);
    EXPECT_EQ(s.capture.deviceTimestampUs, kFirstUs + std::int64_t{i} * 33'333 + 200);
    EXPECT_EQ(m.capture.color.data[2], i);  // the recording's frame, in order
    EXPECT_EQ(m.capture.depth.u16()[0], 500 + i);
    EXPECT_EQ(m.capture.depth.width, 320);
    EXPECT_GT(m.capture.hostTimestampNs, 0);
  }
  const double s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // 30 captures at 30 fps: 29 periods after the first, which is due at the master's start.
  EXPECT_GT(s_, 0.9);
  EXPECT_LT(s_, 1.3);
  EXPECT_EQ((*master)->counters().captures, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ((*master)->counters().dropped, 0u);
}

TEST(K4aSource, TheSubordinateWasStartedBeforeTheMaster) {
  // What the double logged for the test above (and those before it).
  const std::string log = test::readText(sessionDir() + "/double.log");
  const std::size_t sub = log.rfind(std::string("start ") + kSubordinateSerial + " SUBORDINATE");
  const std::size_t master = log.rfind(std::string("start ") + kMasterSerial + " MASTER");
  ASSERT_NE(sub, std::string::npos) << log;
  ASSERT_NE(master, std::string::npos) << log;
  EXPECT_LT(sub, master);
}

}  // namespace
}  // namespace nasion::hal
