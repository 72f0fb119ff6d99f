// Session::open on a session assembled from the fixtures: what it reads, what it skips, and that
// every error names the file.
#include "nasion/firmware/session/Session.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace nasion::firmware {
namespace {

namespace fs = std::filesystem;

const std::string kData = NASION_TEST_DATA_DIR;

// A session directory from the fixtures: two recordings with calibration attachments, a rig, a
// PHM and a truth.csv; `without` is left out.
std::string makeSession(const std::string& name, const std::string& without = "") {
  const fs::path dir = fs::path(::testing::TempDir()) / ("nasion-session-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::pair<const char*, std::string> files[] = {
      {"master.mkv", kData + "/mkv/color-imu-trigger.mkv"},
      {"subordinate.mkv", kData + "/mkv/color-subordinate.mkv"},
      {"rig.json", kData + "/rig/rig-example.json"},
      {"subject.phm", kData + "/phm/small-head.phm"},
      {"truth.csv", kData + "/posecsv/truth-sample.csv"}};
  for (const auto& [to, from] : files) {
    if (without != to) fs::copy_file(from, dir / to);
  }
  return dir.string();
}

TEST(Session, OpensEverything) {
  const std::string dir = makeSession("all");
  SessionOptions o;
  o.poolDepth = 3;
  auto s = Session::open(dir, o);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->paths.master, dir + "/master.mkv");
  EXPECT_EQ(s->paths.truth, dir + "/truth.csv");
  ASSERT_TRUE(s->recording[0] && s->recording[1]);
  EXPECT_EQ(s->recording[0]->pool().capacity(), 3u);
  EXPECT_EQ(s->calibration[0].serial, s->recording[0]->info().device.serial);
  EXPECT_EQ(s->masterConfig().fps, 30);
  EXPECT_EQ(s->masterConfig().syncMode, hal::WiredSyncMode::Master);
  EXPECT_EQ(s->subordinateConfig().syncMode, hal::WiredSyncMode::Subordinate);
  ASSERT_TRUE(s->phm.has_value());
  EXPECT_FALSE(s->phm->vertices.empty());
  ASSERT_TRUE(s->truth.has_value());
  EXPECT_FALSE(s->truth->empty());
  EXPECT_NE(s->rig.ref_T_sub.translation().norm(), 0.0);
}

TEST(Session, OptionalFilesAndOverrides) {
  const std::string dir = makeSession("optional", "truth.csv");
  auto s = Session::open(dir);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE(s->truth.has_value()) << "truth.csv is read when present";
  SessionOptions o;
  o.truth = Load::Required;
  auto required = Session::open(dir, o);
  ASSERT_FALSE(required.ok());
  EXPECT_NE(required.error().message.find(dir + "/truth.csv"), std::string::npos)
      << required.error().message;

  const std::string noPhm = makeSession("no-phm", "subject.phm");
  auto missing = Session::open(noPhm);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find(noPhm + "/subject.phm"), std::string::npos)
      << missing.error().message;
  SessionOptions other;
  other.phmPath = kData + "/phm/small-head.phm";
  auto s2 = Session::open(noPhm, other);
  ASSERT_TRUE(s2.ok()) << s2.error().message;
  EXPECT_EQ(s2->paths.phm, other.phmPath);
  EXPECT_TRUE(s2->phm.has_value());
  SessionOptions skip;
  skip.phm = Load::Skip;
  auto s3 = Session::open(noPhm, skip);
  ASSERT_TRUE(s3.ok()) << s3.error().message;
  EXPECT_FALSE(s3->phm.has_value());
}

TEST(Session, WithoutRecordings) {
  const std::string dir = makeSession("poses-only", "master.mkv");
  SessionOptions o;
  o.recordings = false;
  auto s = Session::open(dir, o);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_FALSE(s->recording[0]);
  auto full = Session::open(dir);
  ASSERT_FALSE(full.ok());
  EXPECT_NE(full.error().message.find(dir + "/master.mkv"), std::string::npos)
      << full.error().message;
}

TEST(Session, ErrorsNameTheFile) {
  const std::string dir = makeSession("bad");
  std::ofstream(dir + "/rig.json") << "{\"format\": ";
  auto s = Session::open(dir);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find(dir + "/rig.json"), std::string::npos) << s.error().message;
  SessionOptions o;
  o.rigPath = kData + "/rig/rig-example.json";
  fs::copy_file(kData + "/mkv/cut-in-header.mkv", dir + "/subordinate.mkv",
                fs::copy_options::overwrite_existing);
  auto cut = Session::open(dir, o);
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().message.find(dir + "/subordinate.mkv"), std::string::npos)
      << cut.error().message;
}

// rig.json was never checked against the recordings: another rig's file, or the two recordings
// in each other's place, tracked with the wrong extrinsics.
TEST(Session, ARigOfOtherDevicesOrSwappedRolesIsRefused) {
  const std::string swapped = makeSession("swapped", "master.mkv");
  fs::remove(swapped + "/subordinate.mkv");
  fs::copy_file(kData + "/mkv/color-subordinate.mkv", swapped + "/master.mkv");
  fs::copy_file(kData + "/mkv/color-imu-trigger.mkv", swapped + "/subordinate.mkv");
  auto s = Session::open(swapped);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find(swapped +
                                   "/rig.json: master.serial and subordinate.serial are swapped"),
            std::string::npos)
      << s.error().message;

  const std::string other = makeSession("other-rig", "rig.json");
  std::ifstream in(kData + "/rig/rig-example.json");
  std::string rig((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  rig.replace(rig.find("000456712712"), 12, "000999999999");
  std::ofstream(other + "/rig.json") << rig;
  auto o = Session::open(other);
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.error().message.find(other + "/rig.json: subordinate.serial is 000999999999, but " +
                                   other + "/subordinate.mkv is device 000456712712"),
            std::string::npos)
      << o.error().message;
}

// A PHM without a usable surface is refused where every tracker gets its model (nasion track,
// the appliance, the benchmarks): the fused tracker once tracked one, valid and 1.7 deg off.
TEST(Session, AHeadModelWithoutAUsableSurfaceIsRefused) {
  const std::string dir = makeSession("unusable-phm", "subject.phm");
  fs::copy_file(kData + "/phm/seed.phm", dir + "/subject.phm");
  auto s = Session::open(dir);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find(dir + "/subject.phm: unusable head model"), std::string::npos)
      << s.error().message;
  fs::remove(dir + "/subject.phm");
  fs::create_directory(dir + "/subject.phm");  // once std::bad_alloc
  auto d = Session::open(dir);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().message.find(dir + "/subject.phm: is a directory"), std::string::npos)
      << d.error().message;
}

}  // namespace
}  // namespace nasion::firmware
