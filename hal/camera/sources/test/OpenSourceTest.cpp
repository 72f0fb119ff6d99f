#include "nasion/hal/camera/OpenSource.hpp"

#include <gtest/gtest.h>

#include <string>

namespace nasion::hal {
namespace {

TEST(OpenSource, ARecordingIsPlayedBackThroughTheInterface) {
  SourceSpec spec;
  spec.path = std::string(NASION_TEST_DATA_DIR) + "/mkv/color-imu-trigger.mkv";
  spec.poolDepth = 2;
  auto s = openCaptureSource(spec);
  ASSERT_TRUE(s.ok()) << s.error().message;
  PooledCapture c;
  EXPECT_EQ((*s)->next(c), ReadStatus::Ok);
  EXPECT_GT(c.capture.deviceTimestampUs, -1);
}

TEST(OpenSource, AMissingRecordingNamesTheFile) {
  SourceSpec spec;
  spec.path = "/nonexistent/master.mkv";
  auto s = openCaptureSource(spec);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("/nonexistent/master.mkv"), std::string::npos);
}

TEST(OpenSource, ALiveSourceWithoutTheBackendSaysSo) {
  if (liveCapturesAvailable()) GTEST_SKIP() << "this build has the live backend";
  SourceSpec spec;
  spec.kind = SourceKind::Live;
  spec.serial = "000123";
  auto s = openCaptureSource(spec);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("Azure Kinect SDK"), std::string::npos);
  EXPECT_NE(s.error().message.find("000123"), std::string::npos);
}

}  // namespace
}  // namespace nasion::hal
