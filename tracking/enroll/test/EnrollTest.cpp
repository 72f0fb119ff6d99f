// The enrollment's steps with known answers: frame registration of synthetic point clouds seen
// under known poses, the skin bias, the mesh subdivision and the regularised normal displacement.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "TestMeshes.hpp"
#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/enroll/Enroll.hpp"

namespace nasion::enroll {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Landmarks on the head-like surface of TestMeshes (RAS about its centre): eyes, brows, nose,
// mouth, chin and jaw where a face has them, each on the surface along its direction.
std::array<core::Vec3, 68> headLandmarks() {
  const auto on = [](double x, double z) {
    const Eigen::Vector3d d = Eigen::Vector3d(x / 75.0, 0.9, z / 85.0).normalized();
    return test::headPoint(d);
  };
  std::array<core::Vec3, 68> lm;
  for (std::size_t i = 0; i <= 16; ++i)
    lm[i] = on(-60.0 + 7.5 * static_cast<double>(i),
               -30.0 - 20.0 * std::sin(static_cast<double>(i) / 16.0 * std::numbers::pi));
  for (std::size_t i = 17; i <= 26; ++i)
    lm[i] = on(-40.0 + 80.0 * static_cast<double>(i - 17) / 9.0, 32.0);
  for (std::size_t i = 27; i <= 35; ++i) lm[i] = on(0.0, 22.0 - 4.0 * static_cast<double>(i - 27));
  for (std::size_t i = 36; i <= 41; ++i) lm[i] = on(30.0 + static_cast<double>(i - 36), 22.0);
  for (std::size_t i = 42; i <= 47; ++i) lm[i] = on(-30.0 - static_cast<double>(i - 42), 22.0);
  for (std::size_t i = 48; i <= 67; ++i)
    lm[i] = on(-20.0 + 2.0 * static_cast<double>(i - 48), -40.0);
  lm[8] = on(0.0, -62.0);
  return lm;
}

TEST(Enroll, FramesSeenUnderKnownPosesRegisterToOneHead) {
  // About 0.8 mm between vertices: the density of a depth image at 700 mm.
  const test::Mesh head =
      test::icosphere(7, [](const Eigen::Vector3d& d) { return test::headPoint(d); });
  const auto lm = headLandmarks();
  core::SplitMix64 rng{7};
  const auto noise = [&rng] { return std::sqrt(3.0) * rng.symmetric(); };  // unit variance
  std::vector<EnrollFrame> frames;
  std::vector<core::Se3> ref_T_head;
  constexpr double kBiasMm = 2.0;
  for (int f = 0; f < 30; ++f) {
    // Turned -35..35 deg and nodded, 700 mm away, the face towards the camera (-z).
    const double yaw = 35.0 * kDeg * std::sin(2 * std::numbers::pi * f / 30.0);
    const double pitch = 12.0 * kDeg * std::sin(4 * std::numbers::pi * f / 30.0);
    // Facing the camera: the head's right to the image's left (-x), anterior to -z, up to -y.
    core::Mat3 face;
    face << -1, 0, 0, 0, 0, -1, 0, -1, 0;
    const core::Mat3 R = Eigen::AngleAxisd(yaw, core::Vec3::UnitY()).toRotationMatrix() *
                         Eigen::AngleAxisd(pitch, core::Vec3::UnitX()).toRotationMatrix() * face;
    const core::Se3 T(R, core::Vec3(5.0 * std::sin(0.3 * f), 0.0, 800.0));
    ref_T_head.push_back(T);
    EnrollFrame fr;
    fr.tUs = f * 33333;
    fr.haveLandmarks = std::abs(yaw) < 20 * kDeg;
    for (std::size_t k = 0; k < 68; ++k)
      fr.landmarks[k] = T * lm[k] + core::Vec3(noise(), noise(), noise()) * 0.7;
    for (std::size_t i = 0; i < head.v.size(); ++i) {
      const core::Vec3 p = T * head.v[i].cast<double>();
      const core::Vec3 n = T.rotation() * head.v[i].cast<double>().normalized();
      if (n.dot(-p.normalized()) < 0.3) continue;  // seen from the camera
      // The range noise and the skin bias along the ray (z grows by the bias).
      const core::Vec3 q = p * (1.0 + (kBiasMm + 0.3 * noise()) / p.z());
      fr.points[0].push_back(q.cast<float>());
    }
    if (fr.haveLandmarks) fr.biasSamples = {static_cast<float>(kBiasMm + 0.5 * noise())};
    frames.push_back(std::move(fr));
  }
  // The bias (as enrollFromFrames removes it) first.
  for (auto& fr : frames) {
    for (auto& p : fr.points[0]) {
      const core::Vec3 d = p.cast<double>();
      p = (d - kBiasMm * d / d.z()).cast<float>();
    }
  }
  EnrollOptions o;
  EnrollReport rep;
  auto g = registerFaceFrames(frames, o, rep);
  ASSERT_TRUE(g.ok()) << g.error().message;
  EXPECT_EQ(rep.framesUsed, frames.size());
  // Every frame's head_T_ref * ref_T_head is the same transform (the true head in the
  // registration's head frame).
  const core::Se3 G0 = g->head_T_ref[g->first] * ref_T_head[g->first];
  double maxT = 0, maxR = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const core::Se3 G = g->head_T_ref[f] * ref_T_head[f];
    const core::Se3 d = G * G0.inverse();
    maxT = std::max(maxT, d.translation().norm());
    maxR = std::max(maxR, core::logSo3(d.rotation()).norm() / kDeg);
  }
  std::printf(
      "[ figure ] 30 frames, +-35 deg: worst relative pose %.3f mm %.3f deg, template RMS "
      "%.3f mm, turned %.1f/%.1f deg\n",
      maxT, maxR, rep.templateRmsMm, rep.yawLeftDeg, rep.yawRightDeg);
  EXPECT_LT(maxT, 0.4);
  EXPECT_LT(maxR, 0.5);  // 0.32 deg measured: the frames turned furthest from the seeds
  EXPECT_NEAR(rep.yawLeftDeg, 35.0, 2.0);
  EXPECT_NEAR(rep.yawRightDeg, 35.0, 2.0);
  EXPECT_LT(rep.templateRmsMm, 0.5);
  // The template lies on the true surface.
  const Surface truth(head.v, head.t);
  double ss = 0;
  for (const auto& v : g->scan.vertices) {
    core::Vec3 q, n;
    const core::Vec3 p = G0.inverse() * v.cast<double>();
    ASSERT_TRUE(truth.closest(p, 5.0, q, n));
    ss += (q - p).squaredNorm();
  }
  EXPECT_LT(std::sqrt(ss / static_cast<double>(g->scan.vertices.size())), 0.15);
}

TEST(Enroll, SubdivisionKeepsTheShape) {
  test::Mesh m = test::icosphere(1, [](const Eigen::Vector3d& d) { return 50.0 * d; });
  const std::size_t v0 = m.v.size(), t0 = m.t.size();
  subdivide(m.v, m.t);
  EXPECT_EQ(m.t.size(), 4 * t0);
  EXPECT_EQ(m.v.size(), v0 + 3 * t0 / 2);  // one new vertex per edge (closed mesh: E = 3F/2)
  // Every new vertex is the midpoint of an edge: inside the sphere by the sagitta, not on it.
  for (std::size_t i = v0; i < m.v.size(); ++i) EXPECT_LT(m.v[i].norm(), 50.0f);
}

TEST(Enroll, NormalDisplacementReachesTheDataAndStaysSmoothBeyond) {
  // The model: a sphere of 88 mm; the data: the front cap (y > 40 mm) of a sphere of 90 mm.
  test::Mesh model = test::icosphere(5, [](const Eigen::Vector3d& d) { return 88.0 * d; });
  test::Mesh cap = test::icosphere(5, [](const Eigen::Vector3d& d) { return 90.0 * d; });
  std::vector<Triangle> capTris;
  for (const auto& t : cap.t)
    if (cap.v[t[0]].y() > 40 && cap.v[t[1]].y() > 40 && cap.v[t[2]].y() > 40) capTris.push_back(t);
  const Surface data(cap.v, capTris);
  const double rms = refineAlongNormals(model.v, model.t, data, 3.0, 0.05, 4);
  EXPECT_LT(rms, 0.1);
  double worstFront = 0, worstBack = 0;
  for (const auto& v : model.v) {
    if (v.y() > 55) worstFront = std::max(worstFront, std::abs(v.norm() - 90.0));
    if (v.y() < -40) worstBack = std::max(worstBack, std::abs(v.norm() - 88.0));
  }
  EXPECT_LT(worstFront, 0.15);  // on the data
  EXPECT_LT(worstBack, 0.3);    // the unseen side stays near where the prior put it
}

TEST(Enroll, TheCoarseToFineScheduleReachesDataBeyondTheFinalDistance) {
  // The prior 8 mm inside the data (a nose or a brow the parametric fit missed): with
  // correspondences within 4 mm nothing moves; from 15 mm down to 3 mm the cap is reached.
  const auto make = [] {
    return test::icosphere(5, [](const Eigen::Vector3d& d) { return 82.0 * d; });
  };
  test::Mesh cap = test::icosphere(5, [](const Eigen::Vector3d& d) { return 90.0 * d; });
  std::vector<Triangle> capTris;
  for (const auto& t : cap.t)
    if (cap.v[t[0]].y() > 40 && cap.v[t[1]].y() > 40 && cap.v[t[2]].y() > 40) capTris.push_back(t);
  const Surface data(cap.v, capTris);
  const auto worstFront = [](const test::Mesh& m) {
    double w = 0;
    for (const auto& v : m.v)
      if (v.y() > 60) w = std::max(w, std::abs(v.norm() - 90.0));
    return w;
  };
  test::Mesh fixed = make();
  refineAlongNormals(fixed.v, fixed.t, data, 3.0, 0.05, 8);
  EXPECT_GT(worstFront(fixed), 7.5) << "the fixed 4 mm schedule finds no correspondence";
  test::Mesh coarse = make();
  RefineSchedule s;
  s.iterations = 8;
  s.startStiffness = 12.0;
  s.endStiffness = 0.5;
  s.startDistanceMm = 15.0;
  s.endDistanceMm = 3.0;
  s.sidewaysRatio = 0.5;
  const double rms = refineAlongNormals(coarse.v, coarse.t, data, s);
  EXPECT_LT(rms, 0.2);
  EXPECT_LT(worstFront(coarse), 0.3);
  double worstBack = 0;
  for (const auto& v : coarse.v)
    if (v.y() < -40) worstBack = std::max(worstBack, std::abs(v.norm() - 82.0));
  // The membrane carries a fraction of the front's 8 mm round to the back (2.4 mm measured), as
  // the fixed schedule carries 0.3 of 2 mm: smooth, not a bulge.
  EXPECT_LT(worstBack, 3.0) << "the unseen side stays near where the prior put it";
}

}  // namespace
}  // namespace nasion::enroll
