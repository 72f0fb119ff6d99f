#include "nasion/tracking/phm/Gltf.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

namespace nasion::phm {
namespace {

// The head scan shipped in assets/head-scan ("Infinite, 3D Head Scan" by Lee
// Perry-Smith, CC BY 3.0).
const std::string kScan =
    std::string(NASION_ASSETS_DIR) + "/head-scan/LeePerrySmith.glb";

std::vector<std::uint8_t> scanBytes() {
  std::ifstream in(kScan, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Gltf, ReadsTheHeadScan) {
  const auto m = loadGlb(kScan);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->positions.size(), 9279u);  // as the asset's README says
  EXPECT_EQ(m->normals.size(), 9279u);
  EXPECT_EQ(m->uvs.size(), 9279u);
  EXPECT_EQ(m->triangles.size(), 17684u);
  Eigen::Vector3f lo = m->positions[0], hi = m->positions[0];
  for (const auto& p : m->positions) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  EXPECT_NEAR(hi.x(), 4.2763, 1e-3);  // the accessor's max
  EXPECT_NEAR(lo.y(), -3.9725, 1e-3);
  for (const auto& n : m->normals) EXPECT_NEAR(n.norm(), 1.0f, 2e-3f);
}

TEST(Gltf, ReadsAMinimalFileWithoutNormals) {
  const auto m = loadGlb(std::string(NASION_TEST_DATA_DIR) + "/glb/triangle.glb");
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->positions.size(), 3u);
  EXPECT_TRUE(m->normals.empty());
  ASSERT_EQ(m->triangles.size(), 1u);
  EXPECT_EQ(m->triangles[0][2], 2u);
}

TEST(Gltf, DamageIsReportedByField) {
  auto good = scanBytes();
  ASSERT_GT(good.size(), 1000u);
  auto check = [](std::vector<std::uint8_t> b, const std::string& want) {
    const auto r = parseGlb(b, "scan.glb");
    ASSERT_FALSE(r.ok()) << want;
    EXPECT_NE(r.error().message.find(want), std::string::npos) << r.error().message;
  };
  check({}, "not a binary glTF file");
  check(std::vector<std::uint8_t>(good.begin(), good.begin() + 5000), "header length");
  auto v3 = good;
  v3[4] = 3;
  check(v3, "glTF version 3");
  // Rewrite the JSON (same length, padded with spaces) to break one field at a time.
  const std::uint32_t jsonLen =
      good[12] | good[13] << 8 | good[14] << 16 | static_cast<std::uint32_t>(good[15]) << 24;
  std::string text(good.begin() + 20, good.begin() + 20 + jsonLen);
  auto withJson = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    t.resize(jsonLen, ' ');
    auto b = good;
    std::copy(t.begin(), t.end(), b.begin() + 20);
    return b;
  };
  check(withJson("\"count\":53052", "\"count\":63052"), "accessors[0]: runs past its bufferView");
  check(withJson("\"POSITION\":1", "\"POSITION\":9"), "accessors[9]: no such accessor");
  check(withJson("\"componentType\":5123", "\"componentType\":5120"),
        "accessors[0].componentType: unsupported");
  EXPECT_TRUE(parseGlb(withJson("\"max\":[9278]", "\"max\":[9278]"), "scan.glb")
                  .ok());  // the helper itself
}

}  // namespace
}  // namespace nasion::phm
