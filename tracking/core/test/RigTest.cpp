#include "nasion/tracking/core/Rig.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "TestData.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

using nlohmann::json;
using test::posesNear;

RigCalibration exampleRig() {
  RigCalibration rig;
  // The study's rig: coplanar, the subordinate 355 mm to the right of the master.
  rig.ref_T_sub = Se3(expSo3(Vec3(0.001, -0.002, 0.0005)), Vec3(355.0, 0.4, -1.2));
  rig.master = {"000123412312", Se3(expSo3(Vec3(0.0862, 0, 0.0011)), Vec3(-32.09, -2.19, 3.91))};
  rig.subordinate = {"000456712712",
                     Se3(expSo3(Vec3(0.1023, 0, 0.0011)), Vec3(-32.03, -2.08, 3.93))};
  return rig;
}

TEST(Rig, SerializeParseRoundTrip) {
  const RigCalibration a = exampleRig();
  const auto b = parseRig(serializeRig(a), "rig.json");
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_TRUE(posesNear(b->ref_T_sub, a.ref_T_sub, 1e-12, 1e-15));
  EXPECT_TRUE(posesNear(b->master.color_T_depth, a.master.color_T_depth, 1e-12, 1e-15));
  EXPECT_TRUE(posesNear(b->subordinate.color_T_depth, a.subordinate.color_T_depth, 1e-12, 1e-15));
  EXPECT_EQ(b->master.serial, a.master.serial);
  EXPECT_EQ(b->subordinate.serial, a.subordinate.serial);
}

TEST(Rig, SaveAndLoadAFile) {
  const std::string path = ::testing::TempDir() + "/nasion-rig-test.json";
  ASSERT_TRUE(saveRig(exampleRig(), path).ok());
  const auto loaded = loadRig(path);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_TRUE(posesNear(loaded->ref_T_sub, exampleRig().ref_T_sub, 1e-12, 1e-15));
  std::remove(path.c_str());
  const auto missing = loadRig(path);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("cannot open"), std::string::npos);
}

TEST(Rig, DepthCamerasChainIntoTheReferenceFrame) {
  const RigCalibration rig = exampleRig();
  const Vec3 pSubDepth(10, 20, 700);
  const Vec3 viaChain = rig.ref_T_sub * (rig.subordinate.color_T_depth * pSubDepth);
  EXPECT_TRUE(test::matricesNear(rig.ref_T_subDepth() * pSubDepth, viaChain, 1e-12));
  EXPECT_TRUE(posesNear(rig.ref_T_masterDepth(), rig.master.color_T_depth, 0, 0));
}

TEST(Rig, TheExampleFileParses) {
  const auto rig = parseRig(test::readData("rig/rig-example.json"), "rig-example.json");
  ASSERT_TRUE(rig.ok()) << rig.error().message;
  EXPECT_NEAR(rig->ref_T_sub.translation().x(), 355.0, 1.0);
}

TEST(Rig, ErrorsNameTheField) {
  const json good = json::parse(serializeRig(exampleRig()));
  const std::pair<std::function<void(json&)>, std::string> cases[] = {
      {[](json& j) { j["format"] = "other"; }, "format: expected \"nasion.rig\""},
      {[](json& j) { j["version"] = 2; }, "version: unsupported version 2"},
      {[](json& j) { j.erase("ref_T_sub"); }, "ref_T_sub: missing"},
      {[](json& j) { j["ref_T_sub"]["t_mm"].erase(0); },
       "ref_T_sub.t_mm: expected 3 numbers, found 2"},
      {[](json& j) {
         j["ref_T_sub"]["q_wxyz"] = {1, 1, 0, 0};
       },
       "ref_T_sub.q_wxyz: not a unit quaternion"},
      {[](json& j) { j["master"]["serial"] = 5; }, "master.serial: expected a string"},
      {[](json& j) {
         j["ref_T_sub"]["q_wxyz"] = {1, 0, 0, 1e-3};
       },  // |q| - 1 = 5e-7: within
       ""},
      {[](json& j) {
         j["ref_T_sub"]["q_wxyz"] = {1, 0, 0, 2e-3};
       },  // 2e-6: not
       "ref_T_sub.q_wxyz: not a unit quaternion"},
      {[](json& j) {
         j["ref_T_sub"]["t_mm"] = {0, 0, 0};
       },
       "ref_T_sub.t_mm: baseline 0.000000 mm is outside 100..1000 mm"},
      {[](json& j) {
         j["ref_T_sub"]["t_mm"] = {99, 0, 5};
       },
       "ref_T_sub.t_mm: baseline 99.126182 mm is outside 100..1000 mm"},
      {[](json& j) {
         j["ref_T_sub"]["t_mm"] = {355000, 0, 0};
       },  // metres taken for mm
       "ref_T_sub.t_mm: baseline 355000.000000 mm is outside 100..1000 mm"},
      {[](json& j) { j["subordinate"]["serial"] = j["master"]["serial"]; },
       "subordinate.serial: the same as master.serial (000123412312)"},
      {[](json& j) { j["subordinate"].erase("color_T_depth"); },
       "subordinate.color_T_depth: missing"},
      {[](json& j) { j["subordinate"]["color_T_depth"]["q_wxyz"][2] = nullptr; },
       "subordinate.color_T_depth.q_wxyz[2]: expected a number"},
  };
  for (const auto& [mutate, expected] : cases) {
    json j = good;
    mutate(j);
    const auto r = parseRig(j.dump(), "rig.json");
    if (expected.empty()) {
      EXPECT_TRUE(r.ok()) << r.error().message;
      continue;
    }
    ASSERT_FALSE(r.ok()) << expected;
    EXPECT_NE(r.error().message.find("rig.json: " + expected), std::string::npos)
        << "got '" << r.error().message << "', wanted '" << expected << "'";
  }
  const auto bad = parseRig("{\"format\": ", "rig.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("not valid JSON at byte"), std::string::npos);
}

TEST(Rig, SerialsMustBeTheRecordingsInTheirRoles) {
  const RigCalibration rig = exampleRig();
  const std::string where[2] = {"s/master.mkv", "s/subordinate.mkv"};
  const std::string same[2] = {"000123412312", "000456712712"};
  EXPECT_TRUE(checkRigSerials(rig, "s/rig.json", same, where).ok());
  const std::string unknown[2] = {"", ""};  // a recording without a serial: nothing to check
  EXPECT_TRUE(checkRigSerials(rig, "s/rig.json", unknown, where).ok());
  const std::string swapped[2] = {"000456712712", "000123412312"};
  const Status s = checkRigSerials(rig, "s/rig.json", swapped, where);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("s/rig.json: master.serial and subordinate.serial are swapped: "
                                   "s/master.mkv is device 000456712712"),
            std::string::npos)
      << s.error().message;
  const std::string other[2] = {"000123412312", "000999999999"};
  const Status o = checkRigSerials(rig, "s/rig.json", other, where);
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.error().message.find("s/rig.json: subordinate.serial is 000456712712, but "
                                   "s/subordinate.mkv is device 000999999999"),
            std::string::npos)
      << o.error().message;
}

}  // namespace
}  // namespace nasion::core
