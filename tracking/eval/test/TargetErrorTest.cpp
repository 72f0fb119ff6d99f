// The TMS target error on known poses.
#include <gtest/gtest.h>

#include "nasion/tracking/eval/TargetError.hpp"

namespace nasion::eval {
namespace {

TEST(TargetError, KnownOffsetsAndMatching) {
  // The model's frame is the head's moved by 5 mm in x; the box tracks the model exactly except
  // for frames 6..9, which are 1 mm off in z, and frame 3, which is invalid.
  const core::Se3 head_T_model(core::Quat::Identity(), core::Vec3(5, 0, 0));
  const std::vector<Target> targets = {{"a", {0, 0, 100}}, {"b", {40, 0, 80}}};
  std::vector<Sample> truth, est;
  for (int i = 0; i < 10; ++i) {
    const core::Se3 ref_T_head(core::expSo3(core::Vec3(0, 0.02 * i, 0)), core::Vec3(i, 0, 600));
    truth.push_back({i * 33333, true, ref_T_head, ""});
    core::Se3 e = ref_T_head * head_T_model;
    if (i >= 6) e = core::Se3(core::Quat::Identity(), core::Vec3(0, 0, 1)) * e;
    est.push_back({i * 33333, i != 3, e, ""});
  }
  est.push_back({999999, true, core::Se3(), ""});  // no truth there: not counted
  const TargetReport r = targetError(est, truth, head_T_model, targets);
  EXPECT_EQ(r.frames, 9u);
  ASSERT_EQ(r.perTarget.size(), 2u);
  EXPECT_EQ(r.all.count, 18u);
  EXPECT_NEAR(r.all.maxMm, 1.0, 1e-9);
  EXPECT_NEAR(r.all.medianMm, 0.0, 1e-9);  // 10 of 18 are exact
  EXPECT_NEAR(r.all.p95Mm, 1.0, 1e-9);
  EXPECT_EQ(r.framesOver5Mm, 0u);
  // Without the model's registration every target is 5 mm off (and more where it turns).
  const TargetReport bad = targetError(est, truth, core::Se3(), targets);
  EXPECT_GT(bad.all.medianMm, 4.9);
  EXPECT_GT(bad.framesOver5Mm, 0u);
}

TEST(TargetError, Percentiles) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  const Percentiles p = percentiles(v);
  EXPECT_EQ(p.count, 100u);
  EXPECT_DOUBLE_EQ(p.medianMm, 50.5);
  EXPECT_DOUBLE_EQ(p.p95Mm, 95);
  EXPECT_DOUBLE_EQ(p.maxMm, 100);
  EXPECT_EQ(percentiles({}).count, 0u);
}

}  // namespace
}  // namespace nasion::eval
