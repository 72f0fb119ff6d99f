// The template merge on known surfaces: noisy frames of a sphere average towards it.
#include <gtest/gtest.h>

#include <cmath>

#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/enroll/TemplateMerge.hpp"

namespace nasion::enroll {
namespace {

TEST(TemplateMerge, FramesAverageTowardsTheSurface) {
  // 16 frames of the same 2000 points of a sphere (R = 90 mm), 1 mm of noise along the normal:
  // the merged points are within about 1/sqrt(16) mm of the sphere.
  constexpr double kR = 90.0;
  core::SplitMix64 rng{3};
  std::vector<core::Vec3> dirs;
  for (int i = 0; i < 2000; ++i) {
    const double z = 0.2 + 0.8 * rng.uniform(), a = 2 * 3.14159265358979 * rng.uniform();
    dirs.emplace_back(std::sqrt(1 - z * z) * std::cos(a), std::sqrt(1 - z * z) * std::sin(a), z);
  }
  TemplateMerge merge(4.0);
  double rawSse = 0;
  for (int f = 0; f < 16; ++f) {
    std::vector<core::Vec3> p, n;
    std::vector<double> w;
    for (const core::Vec3& d : dirs) {
      const double e = std::sqrt(3.0) * rng.symmetric();  // uniform, 1 mm standard deviation
      p.push_back((kR + e) * d);
      n.push_back(d);
      w.push_back(f % 2 ? 1.0 : 0.5);
      rawSse += e * e;
    }
    merge.add(p, n, w);
  }
  const double rawRms = std::sqrt(rawSse / (16.0 * 2000.0));
  EXPECT_NEAR(rawRms, 1.0, 0.05);
  const std::vector<Surfel> s = merge.surfels(8);
  ASSERT_GT(s.size(), 300u);
  double sse = 0;
  for (const Surfel& x : s) {
    const double r = x.pMm.norm() - kR;
    sse += r * r;
    EXPECT_GT(x.normal.dot(x.pMm.normalized()), 0.99);
    EXPECT_GE(x.count, 8u);
  }
  EXPECT_LT(std::sqrt(sse / static_cast<double>(s.size())), 0.4);
}

TEST(TemplateMerge, ConfidenceWeightsAndFilters) {
  TemplateMerge merge(10.0);
  const std::vector<core::Vec3> p = {{1, 1, 1}, {3, 1, 1}, {50, 50, 50}, {1, 2, 1}};
  const std::vector<core::Vec3> n = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 0}};
  const std::vector<double> w = {3.0, 1.0, 0.5, 1.0};  // the last has no normal: skipped
  merge.add(p, n, w);
  EXPECT_EQ(merge.cells(), 2u);
  const std::vector<Surfel> all = merge.surfels();
  ASSERT_EQ(all.size(), 2u);
  const std::vector<Surfel> sure = merge.surfels(1, 1.0);
  ASSERT_EQ(sure.size(), 1u);
  EXPECT_NEAR(sure[0].pMm.x(), 1.5, 1e-12);  // (3 * 1 + 1 * 3) / 4
  EXPECT_DOUBLE_EQ(sure[0].confidence, 4.0);
  EXPECT_EQ(sure[0].count, 2u);
}

}  // namespace
}  // namespace nasion::enroll
