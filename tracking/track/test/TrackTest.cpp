// tracking/track's estimators and the smoothing filter, on exact synthetic geometry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/track/Filter.hpp"
#include "nasion/tracking/track/Geometry.hpp"

namespace nasion::track {
namespace {

constexpr double kDeg = M_PI / 180.0;

View camera(double xMm) {
  View v;
  v.K.fx = v.K.fy = 900;
  v.K.cx = 960;
  v.K.cy = 540;
  v.K.width = 1920;
  v.K.height = 1080;
  v.cam_T_ref = Se3(core::Quat::Identity(), Vec3(-xMm, 0, 0));
  return v;
}

Vec2 pixel(const View& v, const Vec3& p) {
  Vec2 uv;
  EXPECT_TRUE(core::project(v.K, v.cam_T_ref * p, uv));
  return uv;
}

TEST(Geometry, TriangulationRecoversThePointAndItsUncertaintyGrowsWithDepth) {
  const View a = camera(0), b = camera(355);
  Vec3 X;
  core::Mat3 near, far;
  ASSERT_TRUE(
      triangulate(a, pixel(a, Vec3(150, 20, 600)), b, pixel(b, Vec3(150, 20, 600)), 1.0, X, &near));
  EXPECT_LT((X - Vec3(150, 20, 600)).norm(), 1e-6);
  ASSERT_TRUE(triangulate(a, pixel(a, Vec3(150, 20, 1200)), b, pixel(b, Vec3(150, 20, 1200)), 1.0,
                          X, &far));
  EXPECT_GT(far(2, 2), 3.0 * near(2, 2)) << "depth uncertainty grows about with z^2";
}

TEST(Geometry, RobustAlignmentIgnoresAnOutlier) {
  const Se3 T(core::expSo3(Vec3(0.1, -0.2, 0.05)), Vec3(10, -5, 700));
  std::vector<Vec3> src, dst;
  core::SplitMix64 rng(3);
  for (int i = 0; i < 20; ++i) {
    src.emplace_back(rng.symmetric() * 60, rng.symmetric() * 60, rng.symmetric() * 40);
    dst.push_back(T * src.back());
  }
  dst[4] += Vec3(40, 0, 0);  // a wrong landmark
  std::vector<double> w(src.size(), 1.0);
  Se3 est;
  ASSERT_GE(alignRigid(src, dst, w, 8.0, est), 0.0);
  // Cauchy weights bound an outlier's pull without zeroing it: 40 mm off moves the estimate by
  // less than 0.15 mm (an unweighted Kabsch: 2 mm).
  EXPECT_LT((est.translation() - T.translation()).norm(), 0.15);
  EXPECT_LT(w[4], 0.1);
}

TEST(Geometry, PnpConvergesFromAFacingGuess) {
  const View v = camera(0);
  const Se3 T(core::expSo3(Vec3(0.05, 0.3, 0.0)), Vec3(30, 10, 650));
  std::vector<Vec3> model;
  std::vector<Vec2> px;
  core::SplitMix64 rng(5);
  for (int i = 0; i < 30; ++i) {
    model.emplace_back(rng.symmetric() * 50, rng.symmetric() * 60, rng.symmetric() * 30);
    px.push_back(pixel(v, T * model.back()));
  }
  Se3 est(core::Quat::Identity(), Vec3(0, 0, 600));
  ASSERT_GE(solvePnp(v, model, px, 3.0, est), 0.0);
  EXPECT_LT((est.translation() - T.translation()).norm(), 0.01);
}

// The filter on poses with known noise: a still head, a head at constant velocity, and a head that
// starts to move (the lag the filter adds under acceleration).
struct FilterRun {
  double rawRms = 0, filteredRms = 0, meanErr = 0;
};

template <class Truth>
FilterRun runFilter(const FilterConfig& c, Truth truth, double sigmaMm, int frames) {
  PoseFilter f(c);
  core::SplitMix64 rng(11);
  const core::Mat6 cov = core::Mat6::Identity() * sigmaMm * sigmaMm;
  FilterRun r;
  int n = 0;
  for (int k = 0; k < frames; ++k) {
    const std::int64_t t = k * 33'333;
    const Se3 gt = truth(static_cast<double>(t) * 1e-6);
    const Vec3 noise =
        Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()) * sigmaMm * 1.7320508;
    const Se3 meas(gt.rotation(), gt.translation() + noise);
    const Se3 out = f.update(t, meas, cov);
    if (k < 30) continue;  // converged
    r.rawRms += noise.squaredNorm();
    r.filteredRms += (out.translation() - gt.translation()).squaredNorm();
    r.meanErr += (out.translation() - gt.translation()).x();
    ++n;
  }
  r.rawRms = std::sqrt(r.rawRms / n);
  r.filteredRms = std::sqrt(r.filteredRms / n);
  r.meanErr /= n;
  return r;
}

TEST(Filter, SmoothsAStillHeadAndDoesNotLagAtConstantVelocity) {
  FilterConfig c;
  c.enabled = true;
  const FilterRun still = runFilter(
      c, [](double) { return Se3(core::Quat::Identity(), Vec3(0, 0, 700)); }, 0.5, 600);
  const FilterRun moving = runFilter(
      c, [](double s) { return Se3(core::Quat::Identity(), Vec3(100.0 * s, 0, 700)); }, 0.5, 600);
  std::printf(
      "[ figure ] filter, 0.5 mm noise: still %.3f -> %.3f mm RMS; 100 mm/s %.3f -> %.3f "
      "mm RMS, bias %.4f mm\n",
      still.rawRms, still.filteredRms, moving.rawRms, moving.filteredRms, moving.meanErr);
  EXPECT_LT(still.filteredRms, 0.9 * still.rawRms);
  EXPECT_LT(moving.filteredRms, 0.9 * moving.rawRms);
  EXPECT_LT(std::abs(moving.meanErr), 0.05) << "no lag at constant velocity";
}

TEST(Filter, UnderAccelerationTheLagIsBounded) {
  FilterConfig c;
  c.enabled = true;
  // An 80 mm sway at 0.4 Hz (the protocol's; peak acceleration 505 mm/s^2) with noise-free poses
  // of 0.5 mm stated uncertainty: what is left is the filter's own lag.
  double worst = 0;
  PoseFilter f(c);
  for (int k = 0; k < 600; ++k) {
    const double s = k / 30.0;
    const Se3 gt(core::Quat::Identity(), Vec3(80.0 * std::sin(2 * M_PI * 0.4 * s), 0, 700));
    const Se3 out = f.update(k * 33'333, gt, core::Mat6::Identity() * 0.25);
    if (k > 60) worst = std::max(worst, (out.translation() - gt.translation()).norm());
  }
  std::printf("[ figure ] filter lag, 80 mm 0.4 Hz sway: worst error %.3f mm\n", worst);
  EXPECT_LT(worst, 0.3);
}

TEST(Filter, AGapRestartsIt) {
  PoseFilter f({true, 100, 50, 0.2});
  const core::Mat6 cov = core::Mat6::Identity() * 0.25;
  (void)f.update(0, Se3(core::Quat::Identity(), Vec3(0, 0, 700)), cov);
  (void)f.update(33'333, Se3(core::Quat::Identity(), Vec3(0, 0, 700)), cov);
  const Se3 jumped(core::Quat::Identity(), Vec3(50, 0, 700));
  const Se3 out = f.update(1'000'000, jumped, cov);  // 1 s later: a new start, not a blend
  EXPECT_LT((out.translation() - jumped.translation()).norm(), 1e-9);
}

}  // namespace
}  // namespace nasion::track
