// tracking/depth: the point-to-plane residual's Jacobian against central differences, and the
// ICP on exact depth renders of the synthetic face.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nasion/tracking/depth/DepthAgreement.hpp"
#include "nasion/tracking/depth/Icp.hpp"
#include "nasion/tracking/phm/Perturb.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"
#include "nasion/tracking/testing/SyntheticFace.hpp"

namespace nasion::depth {
namespace {

namespace ct = core::test;

Correspondence randomCorrespondence() {
  Correspondence c;
  c.point = Vec3(ct::uniform(-80, 80), ct::uniform(-80, 80), ct::uniform(500, 900));
  c.normal = ct::randomUnitVector();
  c.measured = c.point + ct::randomUnitVector() * ct::uniform(0, 5);
  c.ray = c.measured.normalized();
  return c;
}

// The residual as a function of the pose's left perturbation and of the bias, with the normal
// held (the Jacobian's definition) or turning with the pose.
TEST(Depth, PointToPlaneJacobianMatchesCentralDifferences) {
  for (int trial = 0; trial < 300; ++trial) {
    const Correspondence c = randomCorrespondence();
    const double b = ct::uniform(-3, 3);
    Correspondence cb = c;
    cb.measured = c.measured - b * c.ray;
    core::Vec7 J;
    (void)pointToPlaneResidual(cb, &J);
    const auto f = [&](const core::Vec7& d) {
      Correspondence k = c;
      k.point = Se3::exp(d.head<6>()) * c.point;
      k.measured = c.measured - (b + d(6)) * c.ray;
      return Eigen::Matrix<double, 1, 1>(pointToPlaneResidual(k));
    };
    EXPECT_TRUE(ct::matricesNear(J.transpose(), (ct::numericJacobian<1, 7>(f)), 1e-6));
  }
}

TEST(Depth, TurningTheNormalAddsOnlyTheTermTheLinearisationDrops) {
  for (int trial = 0; trial < 100; ++trial) {
    const Correspondence c = randomCorrespondence();
    core::Vec7 J;
    (void)pointToPlaneResidual(c, &J);
    const auto f = [&](const core::Vec6& d) {
      Correspondence k = c;
      k.point = Se3::exp(d) * c.point;
      k.normal = core::expSo3(d.tail<3>()) * c.normal;
      return Eigen::Matrix<double, 1, 1>(pointToPlaneResidual(k));
    };
    core::Vec6 full = ct::numericJacobian<1, 6>(f).transpose();
    full.tail<3>() -= c.normal.cross(c.point - c.measured);
    EXPECT_TRUE(ct::matricesNear(J.head<6>(), full, 1e-6));
  }
}

struct Scene {
  ct::FaceMesh mesh = ct::syntheticFace();
  ct::SyntheticRig rig = ct::syntheticRig();
  phm::HeadModel phm = ct::headModel<phm::HeadModel>(mesh);
  Se3 truth = ct::facingRig(Vec3(150, -10, 650), 0.2);
  std::vector<std::uint16_t> images[2];
  DepthImages depth;
  explicit Scene(double biasMm = 0.0) {
    for (int c = 0; c < 2; ++c) {
      images[c] = ct::renderDepth(mesh, rig.depth[c], truth, biasMm);
      depth.image[c] = images[c].data();
    }
  }
};

TEST(Depth, IcpConvergesOnExactRenders) {
  const Scene s;
  const PointToPlaneTerm term(s.phm, s.rig.depth, {});
  ASSERT_GT(term.facePoints().size(), 1000u);
  const IcpResult r = icp(term, s.depth, ct::perturbedAboutHead(s.truth), {});
  ASSERT_TRUE(r.ok()) << core::toString(r.status);
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, s.truth, 0.1, 0.1 * M_PI / 180));
  EXPECT_LT(r.rmsMm, 0.5) << "whole-mm depth readings";
  EXPECT_GT(r.inlierFraction, 0.9);
  EXPECT_GT(r.iterations, 1);
  ASSERT_TRUE(r.covariance.allFinite());
  // The head origin's position covariance (p = Exp(d) t: J = [I, -hat(t)]): sigma well within
  // the 0.5 mm the tracker's depth-only fallback demands.
  core::Mat36 J;
  J << core::Mat3::Identity(), -core::hat(r.ref_T_head.translation());
  EXPECT_LT(std::sqrt((J * r.covariance * J.transpose()).diagonal().maxCoeff()), 0.35);
}

// The two depth cameras' agreement: rendered with the rig as it is, judged with the rig as
// calibrated. Where they are the same, the correction is the identity, with the exact PHM or one
// 1.5 mm RMS off (it only says where to look); with the subordinate turned or shifted since, the
// correction is the move, seen from the face.
TEST(Depth, TheDepthCamerasAgreementMeasuresTheRigNotThePhm) {
  const Scene s(1.5);
  const phm::HeadModel off = phm::perturbShape(s.phm, 1.5, 3);
  const auto degrees = [](const Se3& t) { return core::logSo3(t.rotation()).norm() * 180 / M_PI; };
  const Vec3 head = s.truth.translation();
  for (const phm::HeadModel* model : {&s.phm, &off}) {
    const PointToPlaneTerm term(*model, s.rig.depth, {});
    const DepthAgreementResult r = depthAgreement(term, s.depth, s.truth, 1.5);
    ASSERT_TRUE(r.ok()) << core::toString(r.status);
    EXPECT_GT(r.points, 300);
    EXPECT_LT(r.rmsMm, 0.6);
    EXPECT_LT((r.correction * head - head).norm(), 0.2);
    EXPECT_LT(degrees(r.correction), 0.03);
  }
  struct Move {
    const char* name;
    Se3 sub;  // the subordinate depth camera's move since calibration, in its own frame
  };
  for (const Move& m :
       {Move{"0.5 deg yaw", Se3(core::expSo3(Vec3(0, 0.5 * M_PI / 180, 0)), Vec3::Zero())},
        Move{"2 mm along x", Se3(core::Quat::Identity(), Vec3(2.0, 0, 0))}}) {
    SCOPED_TRACE(m.name);
    View calibrated[2] = {s.rig.depth[0], s.rig.depth[1]};
    calibrated[1].cam_T_ref = m.sub * s.rig.depth[1].cam_T_ref;  // rig.json's, not the true one
    const PointToPlaneTerm term(s.phm, calibrated, {});
    const DepthAgreementResult r = depthAgreement(term, s.depth, s.truth, 1.5);
    ASSERT_TRUE(r.ok()) << core::toString(r.status);
    // correction = ref_T_sub(true) * ref_T_sub(calibrated)^-1
    const Se3 expected = s.rig.depth[1].cam_T_ref.inverse() * calibrated[1].cam_T_ref;
    const double want = (expected * head - head).norm(), got = (r.correction * head - head).norm();
    std::printf(
        "[ figure ] depth agreement, subordinate moved %s: the head displaced %.3f mm "
        "(the move: %.3f mm), turned %.3f deg (%.3f)\n",
        m.name, got, want, degrees(r.correction), degrees(expected));
    EXPECT_NEAR(got, want, 0.1 * want);
    EXPECT_NEAR(degrees(r.correction), degrees(expected), 0.1);
  }
}

TEST(Depth, TheBiasGivenIsRemovedFromTheReadings) {
  const Scene s(2.0);
  const PointToPlaneTerm term(s.phm, s.rig.depth, {});
  const IcpResult withBias = icp(term, s.depth, ct::perturbedAboutHead(s.truth), {}, 2.0);
  const IcpResult without = icp(term, s.depth, ct::perturbedAboutHead(s.truth), {}, 0.0);
  ASSERT_TRUE(withBias.ok() && without.ok());
  EXPECT_TRUE(ct::posesNear(withBias.ref_T_head, s.truth, 0.1, 0.1 * M_PI / 180));
  EXPECT_GT((without.ref_T_head.translation() - s.truth.translation()).norm(), 1.0)
      << "a 2 mm bias left in pushes the face away";
}

TEST(Depth, WithoutDepthItFailsWithAStatusNotTheIdentity) {
  const Scene s;
  const PointToPlaneTerm term(s.phm, s.rig.depth, {});
  const Se3 start = ct::perturbedAboutHead(s.truth);
  const IcpResult none = icp(term, DepthImages{}, start, {});
  EXPECT_FALSE(none.ok());
  EXPECT_EQ(none.status, core::SolveStatus::TooFewResiduals);
  EXPECT_TRUE(ct::posesNear(none.ref_T_head, start, 0, 0)) << "where it stopped, not identity";
  EXPECT_EQ(none.rmsMm, -1);
  EXPECT_EQ(none.inliers, 0);
  EXPECT_EQ(none.covariance, core::Mat6::Identity() * 1e6) << "unknown";
  // Far from the face nothing associates within the gate either.
  const IcpResult far =
      icp(term, s.depth, s.truth * Se3(core::Quat::Identity(), Vec3(0, 80, 0)), {});
  EXPECT_EQ(far.status, core::SolveStatus::TooFewResiduals);
}

TEST(Depth, OneCameraIsEnoughAndTheCriteriaStopIt) {
  const Scene s;
  const PointToPlaneTerm term(s.phm, s.rig.depth, {});
  DepthImages one;
  one.image[1] = s.depth.image[1];
  const IcpResult r = icp(term, one, ct::perturbedAboutHead(s.truth), {});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(ct::posesNear(r.ref_T_head, s.truth, 0.2, 0.2 * M_PI / 180));
  IcpCriteria once;
  once.maxIterations = 1;
  const IcpResult step = icp(term, s.depth, ct::perturbedAboutHead(s.truth), once);
  EXPECT_EQ(step.status, core::SolveStatus::MaxIterations);
  EXPECT_EQ(step.iterations, 1);
}

TEST(Depth, TheGateTightensOverTheIterations) {
  const PointToPlaneConfig c;
  EXPECT_EQ(c.gateAt(0), 15.0);
  EXPECT_EQ(c.gateAt(1), 15.0);
  EXPECT_EQ(c.gateAt(2), 7.5);
  EXPECT_EQ(c.gateAt(3), 7.5);
  EXPECT_EQ(c.gateAt(4), 3.75);
  EXPECT_EQ(c.gateAt(7), 3.75);
}

}  // namespace
}  // namespace nasion::depth
