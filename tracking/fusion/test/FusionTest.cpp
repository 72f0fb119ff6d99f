// tracking/fusion: the residual blocks (the landmark term's gradient against the derivative of
// its cost, the bias prior's Jacobian) and the fused solve on exact synthetic frames.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/fusion/FusedSolver.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"
#include "nasion/tracking/testing/SyntheticFace.hpp"

namespace nasion::fusion {
namespace {

namespace ct = core::test;

struct Scene {
  ct::FaceMesh mesh = ct::syntheticFace();
  ct::SyntheticRig rig = ct::syntheticRig();
  phm::HeadModel phm = ct::headModel<phm::HeadModel>(mesh);
  Se3 truth = ct::facingRig(Vec3(150, -10, 650), -0.15);
  std::vector<std::uint16_t> images[2];
  depth::DepthImages depth;
  std::vector<LandmarkObservation> obs;

  explicit Scene(double biasMm = 0.0, double noisePx = 0.0) {
    core::SplitMix64 rng{17};
    for (int c = 0; c < 2; ++c) {
      images[c] = ct::renderDepth(mesh, rig.depth[c], truth, biasMm);
      depth.image[c] = images[c].data();
      for (std::uint8_t i = 17; i < 68; ++i) {
        Vec2 uv;
        EXPECT_TRUE(core::project(rig.color[c].K,
                                  rig.color[c].cam_T_ref * (truth * mesh.landmarks[i]), uv));
        // In sequence (the order gcc gave Vec2's unsequenced arguments): the same on any compiler.
        const double ny = rng.symmetric(), nx = rng.symmetric();
        obs.push_back({c, i, uv + noisePx * Vec2(nx, ny)});
      }
    }
  }
  FusedSolver solver(const FusionConfig& c = {}) const {
    return {c, rig.color, rig.depth, mesh.landmarks, phm};
  }
};

// g = sum w J^T r is the derivative of the half cost 0.5 sum w |r|^2 (every residual inside the
// Huber threshold: weights 1), in the pose's left perturbation: checks the Jacobians, the camera
// each observation is projected into and the landmark it is of.
TEST(Fusion, LandmarkTermGradientIsTheDerivativeOfItsCost) {
  const Scene s(0.0, 1.0);
  const LandmarkTerm term(s.rig.color, s.mesh.landmarks, 3.0, 100.0);
  const Se3 T = ct::perturbedAboutHead(s.truth);
  core::NormalEquations ne;
  LandmarkStats st;
  term.accumulate(s.obs, T, ne, st);
  EXPECT_EQ(st.used, static_cast<int>(s.obs.size()));
  EXPECT_EQ(ne.residuals, 2 * st.used);
  const auto cost = [&](const core::Vec6& d) {
    core::NormalEquations n;
    LandmarkStats k;
    term.accumulate(s.obs, Se3::exp(d) * T, n, k);
    return Eigen::Matrix<double, 1, 1>(0.5 * n.chi2);
  };
  EXPECT_TRUE(
      ct::matricesNear(ne.g.head<6>().transpose(), (ct::numericJacobian<1, 6>(cost)), 1e-5));
  EXPECT_EQ(ne.g(6), 0.0) << "landmarks do not see the depth bias";
  EXPECT_EQ(ne.H.row(6).norm(), 0.0);
}

TEST(Fusion, BiasPriorJacobianAndItsPlaceInTheNormalEquations) {
  const BiasPrior prior{1.2, 0.3};
  double J = 0;
  EXPECT_DOUBLE_EQ(prior.residual(2.0, &J), 0.8);
  const auto f = [&](const Eigen::Matrix<double, 1, 1>& d) {
    return Eigen::Matrix<double, 1, 1>(prior.residual(2.0 + d(0)));
  };
  EXPECT_TRUE(
      ct::matricesNear(Eigen::Matrix<double, 1, 1>(J), (ct::numericJacobian<1, 1>(f)), 1e-9));
  core::NormalEquations ne;
  prior.accumulate(2.0, ne);
  EXPECT_DOUBLE_EQ(ne.H(6, 6), 1.0 / 0.09);
  EXPECT_DOUBLE_EQ(ne.g(6), 0.8 / 0.09);
  EXPECT_EQ(ne.chi2, 0.0);
  EXPECT_EQ(ne.residuals, 0);
}

TEST(Fusion, FusedSolveFindsThePoseAndTheDepthBias) {
  const Scene s(2.0, 0.5);
  const FusedSolver solver = s.solver();
  // With the running estimate at the true bias (after some frames), one frame's solve.
  const SolveResult r = solver.solveFused(ct::perturbedAboutHead(s.truth), s.obs, s.depth, 2.0);
  ASSERT_TRUE(r.ok()) << core::toString(r.status);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, s.truth, 0.2, 0.1 * M_PI / 180));
  EXPECT_NEAR(r.depthBiasMm, 2.0, 0.2);
  EXPECT_EQ(r.quality.landmarks, static_cast<int>(s.obs.size()));
  EXPECT_GT(r.quality.depthPoints, 1000);
  EXPECT_LT(r.quality.reprojRmsPx, 1.0);
  EXPECT_LT(r.quality.icpRmsMm, 0.6);
  EXPECT_TRUE(r.covariance.allFinite());
  // From a running estimate of 0, one frame moves it towards the data; the prior (sigma 0.3 mm)
  // holds it back, because along the line of sight the bias and the translation trade against
  // each other and only the landmarks' weak stereo depth separates them.
  const SolveResult first = solver.solveFused(ct::perturbedAboutHead(s.truth), s.obs, s.depth, 0.0);
  ASSERT_TRUE(first.ok());
  EXPECT_GT(first.depthBiasMm, 0.5);
  EXPECT_LT(first.depthBiasMm, 2.0);
}

TEST(Fusion, WithOneBlockMissingItIsThatBlocksSolve) {
  const Scene s(0.0, 0.5);
  const FusedSolver solver = s.solver();
  const Se3 start = ct::perturbedAboutHead(s.truth);
  const SolveResult noLandmarks = solver.solveFused(start, {}, s.depth, 0.4);
  const SolveResult depthOnly = solver.solveDepthOnly(start, s.depth, 0.4, 8);
  ASSERT_TRUE(noLandmarks.ok());
  EXPECT_EQ(noLandmarks.ref_T_head.matrix(), depthOnly.ref_T_head.matrix());
  EXPECT_EQ(noLandmarks.covariance, depthOnly.covariance);
  EXPECT_EQ(noLandmarks.depthBiasMm, 0.4) << "applied, not estimated";
  EXPECT_EQ(noLandmarks.quality.reprojRmsPx, -1);
  const SolveResult noDepth = solver.solveFused(start, s.obs, depth::DepthImages{}, 0.4);
  const SolveResult landmarksOnly = solver.solveLandmarksOnly(start, s.obs, 8);
  ASSERT_TRUE(noDepth.ok());
  EXPECT_EQ(noDepth.ref_T_head.matrix(), landmarksOnly.ref_T_head.matrix());
  EXPECT_EQ(noDepth.quality.icpRmsMm, -1);
  EXPECT_TRUE(ct::posesNear(noDepth.ref_T_head, s.truth, 1.0, 0.2 * M_PI / 180));
}

TEST(Fusion, TooFewResidualsIsAStatusAndTheCovarianceStaysUnknown) {
  const Scene s;
  const FusedSolver solver = s.solver();
  const Se3 start = ct::perturbedAboutHead(s.truth);
  const std::span<const LandmarkObservation> two(s.obs.data(), 2);  // 4 residuals < 6
  const SolveResult r = solver.solveLandmarksOnly(start, two, 1);
  EXPECT_EQ(r.status, core::SolveStatus::TooFewResiduals);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.quality.landmarks, 2);
  EXPECT_EQ(r.covariance, core::Mat6::Identity() * 1e6);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, start, 0, 0));
  const SolveResult nothing = solver.solveFused(start, {}, depth::DepthImages{}, 0.0);
  EXPECT_EQ(nothing.status, core::SolveStatus::TooFewResiduals);
}

}  // namespace
}  // namespace nasion::fusion
