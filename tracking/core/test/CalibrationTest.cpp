#include "nasion/tracking/core/Calibration.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>

#include "TestData.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

using nlohmann::json;
using test::matricesNear;

const char* kFixture = "calibration/k4a-device-a.json";

DeviceCalibration parsed() {
  auto cal = parseK4aCalibration(test::readData(kFixture), kFixture);
  EXPECT_TRUE(cal.ok()) << (cal.ok() ? "" : cal.error().message);
  return *cal;
}

TEST(Calibration, ParsesTheDeviceFileInTheSdksParameterOrder) {
  const DeviceCalibration c = parsed();
  const Intrinsics& d = c.depth.normalized;
  EXPECT_DOUBLE_EQ(d.cx, 0.5031);
  EXPECT_DOUBLE_EQ(d.cy, 0.5102);
  EXPECT_DOUBLE_EQ(d.fx, 0.4925);
  EXPECT_DOUBLE_EQ(d.fy, 0.4927);
  EXPECT_DOUBLE_EQ(d.k1, 0.5412);
  EXPECT_DOUBLE_EQ(d.k6, -0.0135);
  EXPECT_DOUBLE_EQ(d.p2, -7.1e-5);  // ModelParameters[12]
  EXPECT_DOUBLE_EQ(d.p1, 2.1e-5);   // ModelParameters[13]
  EXPECT_EQ(d.width, 1024);
  EXPECT_EQ(d.height, 1024);
  EXPECT_NEAR(d.metricRadius, 1.74, 1e-6);
  EXPECT_EQ(d.model, LensModel::BrownConrady);
  // MetricRadius 0 in the file means "not estimated": the SDK substitutes 1.7.
  EXPECT_DOUBLE_EQ(c.color.normalized.metricRadius, 1.7);
  EXPECT_EQ(c.color.normalized.width, 4096);
  EXPECT_EQ(c.color.normalized.height, 3072);
  EXPECT_EQ(c.serial, "000123412312");
  // Rt: depth -> color, translation metres in the file, mm here.
  EXPECT_TRUE(matricesNear(c.color_T_depth().translation(), Vec3(-32.09, -2.19, 3.91), 1e-9));
  EXPECT_NEAR(logSo3(c.color_T_depth().rotation()).norm(), std::hypot(0.0862, 0.0011), 1e-6);
  EXPECT_TRUE(matricesNear(c.depth.camera_T_depth.matrix(), Mat4::Identity(), 1e-15));
}

struct ModeCase {
  int binnedW, binnedH, cropX, cropY, outW, outH;
};

// The SDK's mode table (mode_specific_calibration.c), typed in again here independently.
TEST(Calibration, DepthModesFollowTheCropScaleRule) {
  const DeviceCalibration c = parsed();
  const Intrinsics& raw = c.depth.normalized;
  const std::pair<DepthMode, ModeCase> cases[] = {
      {DepthMode::Nfov2x2Binned, {512, 512, 96, 90, 320, 288}},
      {DepthMode::NfovUnbinned, {1024, 1024, 192, 180, 640, 576}},
      {DepthMode::Wfov2x2Binned, {512, 512, 0, 0, 512, 512}},
      {DepthMode::WfovUnbinned, {1024, 1024, 0, 0, 1024, 1024}},
      {DepthMode::PassiveIr, {1024, 1024, 0, 0, 1024, 1024}}};
  for (const auto& [mode, m] : cases) {
    const auto K = depthModeIntrinsics(c.depth, mode);
    ASSERT_TRUE(K.ok()) << toString(mode);
    EXPECT_DOUBLE_EQ(K->cx, raw.cx * m.binnedW - m.cropX - 0.5) << toString(mode);
    EXPECT_DOUBLE_EQ(K->cy, raw.cy * m.binnedH - m.cropY - 0.5) << toString(mode);
    EXPECT_DOUBLE_EQ(K->fx, raw.fx * m.binnedW) << toString(mode);
    EXPECT_DOUBLE_EQ(K->fy, raw.fy * m.binnedH) << toString(mode);
    EXPECT_EQ(K->width, m.outW);
    EXPECT_EQ(K->height, m.outH);
    EXPECT_EQ(imageSize(mode).width, m.outW);
    EXPECT_EQ(imageSize(mode).height, m.outH);
    EXPECT_DOUBLE_EQ(K->k1, raw.k1);  // distortion is resolution-independent
    EXPECT_DOUBLE_EQ(K->metricRadius, raw.metricRadius);
  }
}

TEST(Calibration, ColorResolutionsFollowTheCropScaleRule) {
  const DeviceCalibration c = parsed();
  const Intrinsics& raw = c.color.normalized;
  const std::pair<ColorResolution, ModeCase> cases[] = {
      {ColorResolution::R720p, {1280, 960, 0, 120, 1280, 720}},
      {ColorResolution::R1080p, {1920, 1440, 0, 180, 1920, 1080}},
      {ColorResolution::R1440p, {2560, 1920, 0, 240, 2560, 1440}},
      {ColorResolution::R1536p, {2048, 1536, 0, 0, 2048, 1536}},
      {ColorResolution::R2160p, {3840, 2880, 0, 360, 3840, 2160}},
      {ColorResolution::R3072p, {4096, 3072, 0, 0, 4096, 3072}}};
  for (const auto& [res, m] : cases) {
    const auto K = colorModeIntrinsics(c.color, res);
    ASSERT_TRUE(K.ok()) << toString(res);
    EXPECT_DOUBLE_EQ(K->cx, raw.cx * m.binnedW - m.cropX - 0.5) << toString(res);
    EXPECT_DOUBLE_EQ(K->cy, raw.cy * m.binnedH - m.cropY - 0.5) << toString(res);
    EXPECT_DOUBLE_EQ(K->fx, raw.fx * m.binnedW) << toString(res);
    EXPECT_DOUBLE_EQ(K->fy, raw.fy * m.binnedH) << toString(res);
    EXPECT_EQ(K->width, m.outW);
    EXPECT_EQ(K->height, m.outH);
  }
}

TEST(Calibration, Legacy16By9ColorCalibrationIsReexpressedOn4By3) {
  RawCamera legacy = parsed().color;
  legacy.normalized.width = 4096;
  legacy.normalized.height = 2304;
  const Intrinsics& raw = legacy.normalized;
  const auto K = colorModeIntrinsics(legacy, ColorResolution::R1080p);
  ASSERT_TRUE(K.ok());
  const double cy43 = (raw.cy * 2304 + 384) / 3072;  // normalised on the 4:3 sensor
  const double fy43 = raw.fy * 2304 / 3072;
  EXPECT_NEAR(K->cy, cy43 * 1440 - 180 - 0.5, 1e-9);
  EXPECT_NEAR(K->fy, fy43 * 1440, 1e-9);
  EXPECT_NEAR(K->cx, raw.cx * 1920 - 0.5, 1e-9);
}

TEST(Calibration, WrongSensorSizesAreRejected) {
  DeviceCalibration c = parsed();
  c.depth.normalized.width = 640;
  const auto d = depthModeIntrinsics(c.depth, DepthMode::NfovUnbinned);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find("expected 1024x1024"), std::string::npos);
  c.color.normalized.height = 1000;
  const auto k = colorModeIntrinsics(c.color, ColorResolution::R720p);
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.error().message.find("4:3"), std::string::npos);
}

TEST(Calibration, WriterRoundTrips) {
  const DeviceCalibration a = parsed();
  const std::string text = toK4aCalibrationJson(a);
  const auto b = parseK4aCalibration(text, "written");
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(a.depth.normalized.sdkParameters(), b->depth.normalized.sdkParameters());
  EXPECT_EQ(a.color.normalized.sdkParameters(), b->color.normalized.sdkParameters());
  EXPECT_DOUBLE_EQ(b->color.normalized.metricRadius, 1.7);
  EXPECT_EQ(b->serial, a.serial);
  EXPECT_TRUE(test::posesNear(b->color_T_depth(), a.color_T_depth(), 1e-12, 1e-14));
  // The SDK's reader also needs both IMU entries.
  const json doc = json::parse(text);
  ASSERT_EQ(doc["CalibrationInformation"]["InertialSensors"].size(), 2u);
  EXPECT_EQ(doc["CalibrationInformation"]["InertialSensors"][1]["SensorType"],
            "CALIBRATION_InertialSensorType_Accelerometer");
}

// Each broken file must be rejected with a message naming the file and the field.
TEST(Calibration, ErrorsNameTheFileAndTheField) {
  const json good = json::parse(test::readData(kFixture));
  const std::string cam1 = "CalibrationInformation.Cameras[1]";
  struct Case {
    const char* what;
    std::function<void(json&)> mutate;
    std::string expected;
  };
  const Case cases[] = {
      {"no root", [](json& j) { j.erase("CalibrationInformation"); },
       "CalibrationInformation: missing"},
      {"root not object", [](json& j) { j = json::array(); }, "(document): expected an object"},
      {"no params",
       [](json& j) {
         j["CalibrationInformation"]["Cameras"][1]["Intrinsics"].erase("ModelParameters");
       },
       cam1 + ".Intrinsics.ModelParameters: missing"},
      {"short params",
       [](json& j) {
         auto& p = j["CalibrationInformation"]["Cameras"][1]["Intrinsics"]["ModelParameters"];
         p.erase(p.size() - 1);
         p.erase(p.size() - 1);
       },
       cam1 + ".Intrinsics.ModelParameters: expected 14 numbers (ModelParameterCount), found 12"},
      {"string param",
       [](json& j) {
         j["CalibrationInformation"]["Cameras"][1]["Intrinsics"]["ModelParameters"][3] = "x";
       },
       cam1 + ".Intrinsics.ModelParameters[3]: expected a number"},
      {"count",
       [](json& j) {
         j["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelParameterCount"] = 4;
       },
       "CalibrationInformation.Cameras[0].Intrinsics.ModelParameterCount: expected an integer in "
       "[14, 15]"},
      {"lens model",
       [](json& j) {
         j["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelType"] =
             "CALIBRATION_LensDistortionModelTheta";
       },
       "CalibrationInformation.Cameras[0].Intrinsics.ModelType: unsupported lens model"},
      {"negative fx",
       [](json& j) {
         j["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelParameters"][2] = -0.5;
       },
       "ModelParameters: fx and fy"},
      {"translation",
       [](json& j) { j["CalibrationInformation"]["Cameras"][1]["Rt"]["Translation"].erase(0); },
       cam1 + ".Rt.Translation: expected 3 numbers, found 2"},
      {"rotation",
       [](json& j) { j["CalibrationInformation"]["Cameras"][1]["Rt"]["Rotation"][0] = 2.0; },
       cam1 + ".Rt.Rotation: not a rotation matrix"},
      {"no Rt", [](json& j) { j["CalibrationInformation"]["Cameras"][1].erase("Rt"); },
       cam1 + ".Rt: missing"},
      {"width", [](json& j) { j["CalibrationInformation"]["Cameras"][0]["SensorWidth"] = 1.5; },
       "CalibrationInformation.Cameras[0].SensorWidth: expected an integer"},
      {"radius", [](json& j) { j["CalibrationInformation"]["Cameras"][0]["MetricRadius"] = "big"; },
       "CalibrationInformation.Cameras[0].MetricRadius: expected a number"},
      {"no depth",
       [](json& j) { j["CalibrationInformation"]["Cameras"][0]["Location"] = "elsewhere"; },
       "CalibrationInformation.Cameras: no camera with Location CALIBRATION_CameraLocationD0"},
      {"no color", [](json& j) { j["CalibrationInformation"]["Cameras"].erase(1); },
       "no camera with Location CALIBRATION_CameraLocationPV0"},
      {"location type", [](json& j) { j["CalibrationInformation"]["Cameras"][1]["Location"] = 7; },
       cam1 + ".Location: expected a string"},
      {"cameras type", [](json& j) { j["CalibrationInformation"]["Cameras"] = 3; },
       "CalibrationInformation.Cameras: expected an array"},
  };
  for (const Case& c : cases) {
    json j = good;
    c.mutate(j);
    const auto r = parseK4aCalibration(j.dump(), "cal.json");
    ASSERT_FALSE(r.ok()) << c.what;
    EXPECT_EQ(r.error().message.rfind("cal.json: ", 0), 0u) << r.error().message;
    EXPECT_NE(r.error().message.find(c.expected), std::string::npos)
        << c.what << ": got '" << r.error().message << "', wanted '" << c.expected << "'";
  }
}

TEST(Calibration, MalformedJsonNamesTheByteOffset) {
  const std::string text = test::readData(kFixture);
  const auto r = parseK4aCalibration(text.substr(0, 200), "cut.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("cut.json: not valid JSON at byte"), std::string::npos)
      << r.error().message;
  EXPECT_FALSE(parseK4aCalibration("", "empty.json").ok());
  // A number too large for a double is reported, not thrown (found by the fuzzer).
  const auto overflow = parseK4aCalibration("{\"CalibrationInformation\": 1e999999}", "big.json");
  ASSERT_FALSE(overflow.ok());
  EXPECT_NE(overflow.error().message.find("big.json: not valid JSON"), std::string::npos);
  EXPECT_FALSE(parseK4aCalibration(std::string("\0\xff{", 3), "bin.json").ok());
}

}  // namespace
}  // namespace nasion::core
