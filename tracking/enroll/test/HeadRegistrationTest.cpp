// Registration with known answers: point-to-plane ICP of a synthetic cloud with a known pose, and
// a model registered to a head by landmarks (noisy) then its face.
#include <gtest/gtest.h>

#include <cmath>

#include "TestMeshes.hpp"
#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/enroll/HeadRegistration.hpp"
#include "nasion/tracking/enroll/TmsTargets.hpp"

namespace nasion::enroll {
namespace {

double angleDeg(const core::Se3& a, const core::Se3& b) {
  return core::logSo3(a.rotation() * b.rotation().conjugate()).norm() * 180.0 / 3.14159265358979;
}

core::Se3 knownPose() {
  core::Vec6 xi;
  xi << 4.0, -2.5, 3.0, 0.05, -0.08, 0.06;  // mm, rad (about 3 to 5 degrees)
  return core::Se3::exp(xi);
}

TEST(Icp, RecoversTheKnownPoseOfAFaceCloud) {
  const test::Mesh m = test::icosphere(5, test::headPoint);
  const Surface s(m.v, m.t);
  // The front of the head (what a camera sees), moved by the inverse of the known pose.
  const core::Se3 T = knownPose();
  std::vector<core::Vec3> src;
  for (const auto& v : m.v) {
    if (v.y() > 40) src.push_back(T.inverse() * v.cast<double>());
  }
  ASSERT_GT(src.size(), 500u);
  const IcpResult r = icpPointToPlane(src, s, core::Se3());
  EXPECT_EQ(r.status, IcpStatus::Converged);
  EXPECT_LT((r.target_T_source.translation() - T.translation()).norm(), 0.02);
  EXPECT_LT(angleDeg(r.target_T_source, T), 0.01);
  EXPECT_LT(r.rmsMm, 0.05);
  EXPECT_GT(r.inlierFraction, 0.99);
}

TEST(Icp, TooFewPointsIsAStatusNotIdentity) {
  const test::Mesh m = test::icosphere(3, test::headPoint);
  const Surface s(m.v, m.t);
  const std::vector<core::Vec3> far = {{500, 0, 0}, {0, 500, 0}, {0, 0, 500}};
  const IcpResult r = icpPointToPlane(far, s, core::Se3());
  EXPECT_EQ(r.status, IcpStatus::TooFewPoints);
}

phm::HeadModel headModel(const test::Mesh& m) {
  phm::HeadModel h;
  h.vertices = m.v;
  h.triangles = m.t;
  for (const auto& v : m.v) h.faceMask.push_back(v.y() > 45 && v.z() > -40 ? 1 : 0);
  // Landmarks: the vertices nearest 68 directions over the face.
  for (std::size_t k = 0; k < phm::kLandmarkCount; ++k) {
    const double ax = -0.5 + static_cast<double>(k % 9) / 8.0,
                 az = -0.5 + static_cast<double>(k / 9) / 8.0;
    h.landmarks[k] = test::headPoint(Eigen::Vector3d(ax, 1.0, az).normalized());
  }
  h.points = {{"nasion", test::headPoint(Eigen::Vector3d(0, 1, 0.15).normalized())},
              {"inion", test::headPoint(Eigen::Vector3d(0, -1, 0.1).normalized())},
              {"lpa", test::headPoint(Eigen::Vector3d(-1, 0, -0.05).normalized())},
              {"rpa", test::headPoint(Eigen::Vector3d(1, 0, -0.05).normalized())},
              {"C3", test::headPoint(Eigen::Vector3d(-0.6, 0, 0.8).normalized())},
              {"C4", test::headPoint(Eigen::Vector3d(0.6, 0, 0.8).normalized())},
              {"F3", test::headPoint(Eigen::Vector3d(-0.4, 0.5, 0.7).normalized())},
              {"Fz", test::headPoint(Eigen::Vector3d(0, 0.6, 0.8).normalized())},
              {"Cz", test::headPoint(Eigen::Vector3d(0, 0, 1))}};
  return h;
}

TEST(HeadRegistration, SurfaceRemovesTheLandmarksError) {
  const test::Mesh m = test::icosphere(5, test::headPoint);
  const phm::HeadModel head = headModel(m);
  const Surface headSurface = surfaceOf(head);
  // The model: the same head in another frame (model_T_head = T^-1), its landmarks placed with
  // 2 mm of error each (as landmarks from images are).
  const core::Se3 T = knownPose();  // head_T_model
  phm::HeadModel model = head;
  for (auto& v : model.vertices) v = (T.inverse() * v.cast<double>()).cast<float>();
  core::SplitMix64 rng{7};
  for (auto& l : model.landmarks) {
    const core::Vec3 e(rng.symmetric(), rng.symmetric(), rng.symmetric());
    l = T.inverse() * l + 3.4 * e;  // about 2 mm per axis
  }
  for (auto& p : model.points) p.pMm = T.inverse() * p.pMm;
  auto reg = registerModelToHead(model, head, headSurface);
  ASSERT_TRUE(reg.ok()) << reg.error().message;
  EXPECT_GT(reg->landmarkRmsMm, 1.0);
  const double landmarkOnly = (reg->head_T_model_landmarks.translation() - T.translation()).norm();
  EXPECT_GT(landmarkOnly, 0.1);
  EXPECT_LT((reg->head_T_model.translation() - T.translation()).norm(), 0.05);
  EXPECT_LT(angleDeg(reg->head_T_model, T), 0.02);

  // Target error with the registration: the model's pose is the truth's composed with T^-1.
  auto targets = tmsTargets(head);
  ASSERT_TRUE(targets.ok()) << targets.error().message;
  ASSERT_EQ(targets->size(), 6u);
  EXPECT_NEAR(((*targets)[5].pHeadMm - (*targets)[0].pHeadMm).norm(), kCorticalDepthMm, 1e-9);
  std::vector<eval::Sample> truth, est;
  for (int i = 0; i < 10; ++i) {
    core::Vec6 xi;
    xi << 10.0 * i, 0, 600, 0.01 * i, 0.02 * i, 0;
    const core::Se3 ref_T_head = core::Se3::exp(xi);
    truth.push_back({i * 33333, true, ref_T_head, ""});
    est.push_back({i * 33333, true, ref_T_head * T, ""});
  }
  const eval::TargetReport good = eval::targetError(est, truth, reg->head_T_model, *targets);
  EXPECT_EQ(good.frames, 10u);
  EXPECT_LT(good.all.maxMm, 0.1);
  const eval::TargetReport landmarksOnly =
      eval::targetError(est, truth, reg->head_T_model_landmarks, *targets);
  EXPECT_GT(landmarksOnly.all.medianMm, good.all.medianMm);
}

TEST(TmsTargets, MissingPointIsNamed) {
  phm::HeadModel h;
  h.points = {{"C3", core::Vec3::Zero()}};
  auto t = tmsTargets(h);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().message.find("'C4'"), std::string::npos) << t.error().message;
}

}  // namespace
}  // namespace nasion::enroll
