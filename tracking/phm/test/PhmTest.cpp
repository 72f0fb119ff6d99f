#include "nasion/tracking/phm/Phm.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

namespace nasion::phm {
namespace {

// A UV sphere of radius 90 mm as a stand-in head, with landmarks and named points on it.
HeadModel sphere(int rings, int segments) {
  HeadModel m;
  m.subjectId = "synthetic-03";
  for (int r = 0; r <= rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double th = M_PI * r / rings, ph = 2 * M_PI * s / segments;
      const Eigen::Vector3f n(static_cast<float>(std::sin(th) * std::cos(ph)),
                              static_cast<float>(std::sin(th) * std::sin(ph)),
                              static_cast<float>(std::cos(th)));
      m.vertices.push_back(90.0f * n);
      m.normals.push_back(n);
      m.faceMask.push_back(n.y() > 0.5f ? 1 : 0);
    }
  }
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const auto a = static_cast<std::uint32_t>(r * segments + s),
                 b = static_cast<std::uint32_t>(r * segments + (s + 1) % segments);
      m.triangles.push_back({a, b, a + static_cast<std::uint32_t>(segments)});
      m.triangles.push_back(
          {b, b + static_cast<std::uint32_t>(segments), a + static_cast<std::uint32_t>(segments)});
    }
  }
  for (std::size_t i = 0; i < kLandmarkCount; ++i)
    m.landmarks[i] = core::Vec3(static_cast<double>(i), 80.0, -10.0);
  m.points = {{"nasion", {0, 0, 0}},
              {"inion", {0, -190, 10}},
              {"lpa", {-75, -90, -30}},
              {"rpa", {75, -90, -30}},
              {"Cz", {0, -95, 95}}};
  m.provenance = R"({"source":"synthetic","model":"sphere"})";
  return m;
}

TEST(Phm, RoundTripKeepsEverything) {
  const HeadModel a = sphere(20, 30);
  auto bytes = serializePhm(a);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto b = parsePhm(*bytes, "mem.phm");
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(b->subjectId, a.subjectId);
  EXPECT_EQ(b->vertices, a.vertices);
  EXPECT_EQ(b->normals, a.normals);
  EXPECT_EQ(b->triangles, a.triangles);
  EXPECT_EQ(b->faceMask, a.faceMask);
  EXPECT_EQ(b->landmarks, a.landmarks);
  ASSERT_EQ(b->points.size(), 5u);
  EXPECT_EQ(b->points[4].name, "Cz");
  EXPECT_EQ(b->find("inion")->pMm, core::Vec3(0, -190, 10));
  EXPECT_EQ(b->find("T7"), nullptr);
  EXPECT_EQ(b->provenance, a.provenance);
}

TEST(Phm, DamageIsReportedWithOffsetAndSection) {
  const auto good = *serializePhm(sphere(6, 8));
  auto expectError = [&](std::vector<std::uint8_t> bytes, const std::string& want) {
    const auto r = parsePhm(bytes, "s.phm");
    ASSERT_FALSE(r.ok()) << want;
    EXPECT_NE(r.error().message.find(want), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.rfind("s.phm: offset ", 0), 0u) << r.error().message;
  };
  expectError({}, "not a PHM file");
  expectError(std::vector<std::uint8_t>(good.begin(), good.begin() + 100), "truncated");
  auto flipped = good;
  flipped[200] ^= 0x40;
  expectError(flipped, "checksum mismatch");
  auto version = good;
  version[8] = 2;
  expectError(version, "version 2");
  // Damage that keeps the checksum valid: rebuild the CRC after editing.
  auto recrc = [](std::vector<std::uint8_t>& b) {
    const std::uint32_t c = crc32(std::span<const std::uint8_t>(b).subspan(28));
    for (int i = 0; i < 4; ++i)
      b[24 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (8 * i));
  };
  HeadModel m = sphere(6, 8);
  m.triangles[3][1] = 9999;
  auto badTri = *serializePhm(m);
  expectError(badTri, "section TRIS: triangle 3 references vertex 9999 of 56");
  m = sphere(6, 8);
  m.faceMask.pop_back();
  EXPECT_FALSE(serializePhm(m).ok());  // the writer refuses it too
  auto noLm = good;
  const char* tag = "LM68";
  auto it = std::search(noLm.begin(), noLm.end(), tag, tag + 4);
  ASSERT_NE(it, noLm.end());
  std::memcpy(&*it, "XXXX", 4);  // an unknown section is skipped: LM68 is then missing
  recrc(noLm);
  expectError(noLm, "section LM68 is missing");
  HeadModel longName = sphere(4, 4);
  longName.points.push_back({"a-name-too-long-for-16", {}});
  EXPECT_FALSE(serializePhm(longName).ok());
}

TEST(Phm, SaveLoadAndLoadTime) {
  const std::string path = ::testing::TempDir() + "/nasion-test.phm";
  const HeadModel big = sphere(300, 400);  // 120k vertices, 240k triangles: a dense head scan
  ASSERT_TRUE(savePhm(big, path).ok());
  const auto t0 = std::chrono::steady_clock::now();
  const auto loaded = loadPhm(path);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(loaded->vertices.size(), big.vertices.size());
  std::printf("phm: %zu vertices, %zu triangles loaded in %.1f ms\n", loaded->vertices.size(),
              loaded->triangles.size(), ms);
  std::remove(path.c_str());
  EXPECT_FALSE(loadPhm(path).ok());
}

}  // namespace
}  // namespace nasion::phm
