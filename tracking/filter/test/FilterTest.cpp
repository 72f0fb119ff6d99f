// tracking/filter: the smoothing filter on poses with known noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/filter/Filter.hpp"

namespace nasion::filter {
namespace {

using core::Se3;
using core::Vec3;

// The filter on poses with known noise: a still head, a head at constant velocity, and a head that
// starts to move (the lag the filter adds under acceleration).
struct FilterRun {
  double rawRms = 0, filteredRms = 0, meanErr = 0;
};

template <class Truth>
FilterRun runFilter(const FilterConfig& c, Truth truth, double sigmaMm, int frames) {
  PoseFilter f(c);
  core::SplitMix64 rng{11};
  const core::Mat6 cov = core::Mat6::Identity() * sigmaMm * sigmaMm;
  FilterRun r;
  int n = 0;
  for (int k = 0; k < frames; ++k) {
    const std::int64_t t = k * std::int64_t{33'333};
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
    const Se3 out = f.update(k * std::int64_t{33'333}, gt, core::Mat6::Identity() * 0.25);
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
}  // namespace nasion::filter
