// tracking/stereo's estimators on exact synthetic geometry, and the reprojection residual's
// Jacobian against central differences.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/stereo/Pnp.hpp"
#include "nasion/tracking/stereo/Reprojection.hpp"
#include "nasion/tracking/stereo/RigidAlignment.hpp"
#include "nasion/tracking/stereo/Triangulation.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::stereo {
namespace {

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

TEST(Stereo, TriangulationRecoversThePointAndItsUncertaintyGrowsWithDepth) {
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

TEST(Stereo, RobustAlignmentIgnoresAnOutlier) {
  const Se3 T(core::expSo3(Vec3(0.1, -0.2, 0.05)), Vec3(10, -5, 700));
  std::vector<Vec3> src, dst;
  core::SplitMix64 rng{3};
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

TEST(Stereo, LandmarkPairsGiveThePoseAndSkipPairsThatDoNotTriangulate) {
  const View a = camera(0), b = camera(355);
  const Se3 T(core::expSo3(Vec3(0.05, 0.25, -0.1)), Vec3(170, -10, 650));
  std::vector<Vec3> model;
  std::vector<Vec2> uvA, uvB;
  core::SplitMix64 rng{7};
  for (int i = 0; i < 30; ++i) {
    model.emplace_back(rng.symmetric() * 50, rng.symmetric() * 60, rng.symmetric() * 30);
    uvA.push_back(pixel(a, T * model.back()));
    uvB.push_back(pixel(b, T * model.back()));
  }
  uvB[3] = Vec2(1e9, 1e9);  // does not undistort: skipped, not an outlier
  Se3 est;
  ASSERT_GE(alignToLandmarkPairs(a, uvA, b, uvB, model, 1.0, 8.0, est), 0.0);
  EXPECT_TRUE(core::test::posesNear(est, T, 1e-6, 1e-8));
  EXPECT_LT(alignToLandmarkPairs(a, {uvA.data(), 2}, b, {uvB.data(), 2}, model, 1.0, 8.0, est), 0.0)
      << "two pairs do not fix a pose";
}

TEST(Stereo, PnpConvergesFromAFacingGuess) {
  const View v = camera(0);
  const Se3 T(core::expSo3(Vec3(0.05, 0.3, 0.0)), Vec3(30, 10, 650));
  std::vector<Vec3> model;
  std::vector<Vec2> px;
  core::SplitMix64 rng{5};
  for (int i = 0; i < 30; ++i) {
    model.emplace_back(rng.symmetric() * 50, rng.symmetric() * 60, rng.symmetric() * 30);
    px.push_back(pixel(v, T * model.back()));
  }
  Se3 est(core::Quat::Identity(), Vec3(0, 0, 600));
  ASSERT_GE(solvePnp(v, model, px, 3.0, est), 0.0);
  EXPECT_LT((est.translation() - T.translation()).norm(), 0.01);
}

// The landmark residual's analytic Jacobian wrt the left perturbation of the pose, in a camera
// that is itself rotated and offset in S_ref, with lens distortion.
TEST(Stereo, ReprojectionJacobianMatchesCentralDifferences) {
  View v = camera(355);
  v.cam_T_ref = Se3(core::expSo3(Vec3(0.02, -0.3, 0.01)), Vec3(-340, 5, 60));
  v.K.k1 = 0.3;
  v.K.k2 = -0.05;
  v.K.p1 = 1e-3;
  v.K.p2 = -5e-4;
  for (int trial = 0; trial < 200; ++trial) {
    const Se3 ref_T_head(core::expSo3(core::test::randomRotationVector(0.4)),
                         Vec3(core::test::uniform(50, 300), core::test::uniform(-80, 80),
                              core::test::uniform(550, 900)));
    const Vec3 pHead = core::test::randomUnitVector() * core::test::uniform(0, 90);
    const Vec2 uv(core::test::uniform(0, 1920), core::test::uniform(0, 1080));
    Vec2 r;
    Mat26 J;
    ASSERT_TRUE(reprojectionResidual(v, ref_T_head * pHead, uv, r, &J));
    const auto f = [&](const core::Vec6& d) {
      Vec2 rd;
      EXPECT_TRUE(reprojectionResidual(v, (Se3::exp(d) * ref_T_head) * pHead, uv, rd));
      return rd;
    };
    EXPECT_TRUE(core::test::matricesNear(J, (core::test::numericJacobian<2, 6>(f)), 1e-5));
  }
}

}  // namespace
}  // namespace nasion::stereo
