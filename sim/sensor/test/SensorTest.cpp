#include "nasion/sim/sensor/Sensor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nasion/sim/sensor/Noise.hpp"

namespace nasion::sim {
namespace {

TEST(Noise, TableIsAStandardNormal) {
  const auto& g = gaussianTable();
  ASSERT_EQ(g.size(), 65536u);
  double mean = 0, var = 0;
  for (float v : g) mean += v;
  mean /= static_cast<double>(g.size());
  for (float v : g) var += (v - mean) * (v - mean);
  var /= static_cast<double>(g.size());
  EXPECT_NEAR(mean, 0.0, 1e-6);
  EXPECT_NEAR(var, 1.0, 2e-3);  // quantiles of 65536 equal cells: the tails are cut at 4.3 sigma
  for (std::size_t i = 1; i < g.size(); ++i) ASSERT_LE(g[i - 1], g[i]);
}

// A fronto-parallel plane at zMm seen by a w x h depth camera, every ray inside the lens model.
struct Plane {
  int w = 8, h = 6;
  std::vector<float> z, cosInc;
  std::vector<std::uint8_t> skin;
  std::vector<Eigen::Vector3f> rays;
  Plane(float zMm, std::uint8_t isSkin)
      : z(48, zMm), cosInc(48, 1.0f), skin(48, isSkin), rays(48, Eigen::Vector3f(0, 0, 1)) {}
  DepthScene scene() const { return {w, h, z, cosInc, skin, rays}; }
};

SensorOptions noiseless() {
  SensorOptions s;
  s.depthNoiseAMm = s.depthNoiseBMm = 0;
  s.depthSkinBiasMm = 0;
  s.flyingProbability = 0;
  return s;
}

TEST(Depth, NoiselessDepthIsTheSurfaceQuantisedToAMillimetre) {
  const Plane p(712.4f, 0);
  std::vector<std::uint16_t> depth(48), ir(48);
  senseDepth(p.scene(), noiseless(), 1, depth.data(), ir.data());
  for (std::size_t i = 0; i < depth.size(); ++i) {
    EXPECT_EQ(depth[i], 712);
    EXPECT_GT(ir[i], 100);  // a return: amplitude well above the no-return floor (20..35)
  }
}

TEST(Depth, SkinReadsLongByTheBias) {
  SensorOptions s = noiseless();
  s.depthSkinBiasMm = 2.0;
  const Plane p(700.0f, 1);
  std::vector<std::uint16_t> depth(48), ir(48);
  senseDepth(p.scene(), s, 1, depth.data(), ir.data());
  for (std::uint16_t d : depth) EXPECT_EQ(d, 702);
}

TEST(Depth, NoDepthAtGrazingIncidenceOutsideTheRangeOrTheLens) {
  Plane p(700.0f, 0);
  p.cosInc[3] = static_cast<float>(std::cos(85.0 * M_PI / 180));  // beyond 80 deg
  p.rays[4].setZero();                                            // outside the lens model
  p.z[5] = 400.0f;                                                // nearer than 500 mm
  p.z[6] = 0.0f;                                                  // nothing there
  std::vector<std::uint16_t> depth(48), ir(48);
  senseDepth(p.scene(), noiseless(), 1, depth.data(), ir.data());
  for (std::size_t i = 3; i <= 6; ++i) EXPECT_EQ(depth[i], 0) << i;
  // No return at all: IR at its floor. Too near is out of the depth range, but the IR sees it.
  for (std::size_t i : {3u, 4u, 6u}) EXPECT_LT(ir[i], 36) << i;
  EXPECT_GT(ir[5], 1000);
  EXPECT_EQ(depth[2], 700);
}

TEST(Depth, NoiseHasTheModelledSigma) {
  SensorOptions s = noiseless();
  s.depthNoiseAMm = 3.0;  // large against the 1 mm quantisation
  s.depthNoiseBMm = 0.0;
  Plane p(1000.0f, 0);
  p.w = 48;
  p.h = 1;
  double sum = 0, sum2 = 0;
  int n = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    std::vector<std::uint16_t> depth(48), ir(48);
    senseDepth(p.scene(), s, seed, depth.data(), ir.data());
    for (std::uint16_t d : depth) {
      sum += d;
      sum2 += static_cast<double>(d) * d;
      ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 1000.0, 0.2);
  EXPECT_NEAR(sd, std::sqrt(9.0 + 1.0 / 12.0), 0.15);
}

TEST(Color, NoiseOnlyWhereASurfaceIsAndTheSameForTheSameSeed) {
  Rasterizer r(16, 16, 3);
  core::Intrinsics K;
  K.fx = K.fy = 20;
  K.cx = K.cy = 7.5;
  K.width = K.height = 16;
  const std::vector<Eigen::Vector3f> pts = {{-100, -100, 400}, {100, -100, 400}, {0, 100, 400}};
  const std::vector<Triangle> tris = {{0, 1, 2}};
  r.draw(pts, tris, 0, K);
  SensorOptions s;
  s.colorReadNoise = 10;
  std::vector<std::uint8_t> a(16 * 16 * 3, 128), b = a;
  addColorNoise(r, s, 5, a.data());
  addColorNoise(r, s, 5, b.data());
  EXPECT_EQ(a, b);
  int changed = 0;
  for (std::size_t i = 0; i < 16 * 16; ++i) {
    const bool covered = r.surface()[i] != kNoSurface;
    const bool differs = a[i * 3] != 128 || a[i * 3 + 1] != 128 || a[i * 3 + 2] != 128;
    if (!covered) {
      EXPECT_FALSE(differs) << i;
    }
    changed += differs ? 1 : 0;
  }
  EXPECT_GT(changed, 20);
}

TEST(Color, MotionBlurAveragesSamplesCentredOnTheFrame) {
  SensorOptions s;
  s.motionBlurMs = 10;
  MotionBlur blur(s, 3);
  ASSERT_TRUE(blur.on());
  EXPECT_DOUBLE_EQ(blur.offsetS(0), -0.005);
  EXPECT_DOUBLE_EQ(blur.offsetS(1), 0.0);
  EXPECT_DOUBLE_EQ(blur.offsetS(MotionBlur::kSamples - 1), 0.005);
  const std::uint8_t x[3] = {0, 30, 255}, y[3] = {30, 60, 255}, z[3] = {60, 90, 0};
  blur.clear();
  blur.add(x);
  blur.add(y);
  blur.add(z);
  std::uint8_t out[3];
  blur.average(out);
  EXPECT_EQ(out[0], 30);
  EXPECT_EQ(out[1], 60);
  EXPECT_EQ(out[2], 170);
  EXPECT_FALSE(MotionBlur(SensorOptions{}, 3).on());
}

TEST(Drops, WindowsDropTheirDeviceAndRandomDropsHitTheSubordinateAtTheirRate) {
  const std::vector<DropWindow> w = {{0, 1.0, 0.5}};
  EXPECT_TRUE(dropped(w, 0.0, 1, 0, 1.2, 36));
  EXPECT_FALSE(dropped(w, 0.0, 1, 1, 1.2, 36));
  EXPECT_FALSE(dropped(w, 0.0, 1, 0, 1.5, 45));
  int n = 0;
  for (std::int64_t k = 0; k < 20000; ++k) {
    n += dropped({}, 0.1, 7, 1, 0.0, k) ? 1 : 0;
    EXPECT_FALSE(dropped({}, 0.1, 7, 0, 0.0, k));
  }
  EXPECT_NEAR(n / 20000.0, 0.1, 0.01);
}

}  // namespace
}  // namespace nasion::sim
