#include "nasion/tracking/phm/Phm.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "nasion/tracking/phm/Gltf.hpp"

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

TEST(Phm, LoadRefusesADirectoryAndNamesIt) {
  // A directory once made readFile trust tellg and ask for an absurd buffer (std::bad_alloc).
  const std::string dir = ::testing::TempDir();
  const auto r = loadPhm(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(dir + ": is a directory"), std::string::npos)
      << r.error().message;
  const auto g = loadGlb(dir);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().message.find("is a directory"), std::string::npos) << g.error().message;
}

// Models without a usable surface, each once loaded and tracked ("TRACKING, valid, 1.7 deg
// off"): the file is well formed, so only the load-time validation can refuse them.
TEST(Phm, LoadRefusesAModelWithoutAUsableSurfaceNamingTheReason) {
  const std::string path = ::testing::TempDir() + "/nasion-unusable.phm";
  const HeadModel good = sphere(120, 60);  // the poles' zero-area fans: 1/120 of the triangles
  ASSERT_TRUE(validatePhm(good, "good.phm").ok()) << validatePhm(good, "good.phm").error().message;
  const auto refused = [&](const HeadModel& m, const std::string& want) {
    ASSERT_TRUE(savePhm(m, path).ok());
    const auto r = loadPhm(path);
    ASSERT_FALSE(r.ok()) << want;
    EXPECT_NE(r.error().message.find(path + ": unusable head model: " + want), std::string::npos)
        << r.error().message;
  };
  HeadModel m;  // nothing at all, as serializePhm writes it
  m.subjectId = "empty";
  m.landmarks.fill(core::Vec3::Zero());  // Eigen leaves them uninitialised
  refused(m, "0 vertices");
  m = good;
  m.normals[12] = Eigen::Vector3f::Zero();
  refused(m, "normal 12 has length 0");
  m = good;
  m.vertices[7] = Eigen::Vector3f(5e4f, 0, 0);
  refused(m, "vertex 7 is not finite or farther than 1000 mm");
  m = good;
  for (auto& v : m.vertices) v = Eigen::Vector3f(1, 2, 3);  // every triangle collapsed
  refused(m, "14400 of 14400 triangles have no area");
  m = good;
  m.triangles[5] = {4, 4, 9};
  refused(m, "triangle 5 repeats a vertex");
  m = good;
  std::fill(m.faceMask.begin(), m.faceMask.end(), 0);
  refused(m, "the face mask is empty");
  m = good;
  std::fill(m.faceMask.begin(), m.faceMask.end(), 0);
  m.faceMask[1000] = m.faceMask[1001] = m.faceMask[1060] = 1;  // one triangle's worth
  refused(m, "the face region's triangles cover");
  m = good;
  m.landmarks.fill(core::Vec3::Zero());
  refused(m, "the 68 landmarks lie within 0.000000 mm");
  ASSERT_TRUE(savePhm(good, path).ok());
  EXPECT_TRUE(loadPhm(path).ok());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace nasion::phm
