#include "nasion/tracking/phm/Perturb.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace nasion::phm {
namespace {

// A head-sized sphere (radius 90 mm) sampled on a latitude/longitude grid; the face is the cap
// facing +y. Two landmarks sit on vertices.
HeadModel ball() {
  HeadModel m;
  for (int r = 1; r < 60; ++r) {
    for (int s = 0; s < 120; ++s) {
      const double th = M_PI * r / 60.0, ph = 2 * M_PI * s / 120.0;
      const Eigen::Vector3d n(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                              std::cos(th));
      m.vertices.push_back((90.0 * n).cast<float>());
      m.normals.push_back(n.cast<float>());
      m.faceMask.push_back(n.y() > 0.6 ? 1 : 0);
    }
  }
  m.landmarks.fill(core::Vec3::Zero());
  m.landmarks[30] = m.vertices[30 * 120 + 30].cast<double>();  // on the face (y = 90 mm)
  m.landmarks[8] = m.vertices[40 * 120 + 28].cast<double>();
  return m;
}

double faceRms(const HeadModel& a, const HeadModel& b) {
  double se = 0;
  int n = 0;
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    if (!a.faceMask[i]) continue;
    se += (b.vertices[i] - a.vertices[i]).cast<double>().squaredNorm();
    ++n;
  }
  return std::sqrt(se / n);
}

// The best rigid fit (Kabsch) of b's face onto a's: its rotation (deg) and translation (mm).
std::pair<double, double> rigidFit(const HeadModel& a, const HeadModel& b) {
  std::vector<int> idx;
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    if (a.faceMask[i]) idx.push_back(static_cast<int>(i));
  Eigen::Matrix3Xd src(3, idx.size()), dst(3, idx.size());
  for (std::size_t j = 0; j < idx.size(); ++j) {
    src.col(static_cast<Eigen::Index>(j)) =
        b.vertices[static_cast<std::size_t>(idx[j])].cast<double>();
    dst.col(static_cast<Eigen::Index>(j)) =
        a.vertices[static_cast<std::size_t>(idx[j])].cast<double>();
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, false);
  const double deg =
      Eigen::AngleAxisd(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).angle() * 180 / M_PI;
  return {deg, T.topRightCorner<3, 1>().norm()};
}

TEST(PerturbShape, HasTheRequestedRmsOverTheFaceAndNoRigidPart) {
  const HeadModel m = ball();
  double largestRemovedDeg = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    RigidPart removed;
    const HeadModel p = perturbShape(m, 1.5, seed, &removed);
    EXPECT_NEAR(faceRms(m, p), 1.5, 1e-4) << "seed " << seed;
    const auto [deg, mm] = rigidFit(m, p);
    // The linearised removal leaves only second-order terms (~rms^2 / radius).
    EXPECT_LT(deg, 0.02) << "seed " << seed;
    EXPECT_LT(mm, 0.05) << "seed " << seed;
    largestRemovedDeg = std::max(largestRemovedDeg, removed.rotationDeg);
  }
  // The raw bump field does tilt the face: what was removed is not negligible.
  EXPECT_GT(largestRemovedDeg, 0.1);
}

TEST(PerturbShape, IsDeterministicBySeed) {
  const HeadModel m = ball();
  const HeadModel a = perturbShape(m, 1.5, 7), b = perturbShape(m, 1.5, 7),
                  c = perturbShape(m, 1.5, 8);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_GT(faceRms(a, c), 0.1);
}

TEST(PerturbShape, LandmarksMoveWithTheSurfaceUnderThem) {
  const HeadModel m = ball();
  const HeadModel p = perturbShape(m, 1.5, 3);
  for (const auto& [lm, v] : {std::pair{30, 30 * 120 + 30}, std::pair{8, 40 * 120 + 28}}) {
    const core::Vec3 moved =
        p.landmarks[static_cast<std::size_t>(lm)] - m.landmarks[static_cast<std::size_t>(lm)];
    const core::Vec3 surface =
        (p.vertices[static_cast<std::size_t>(v)] - m.vertices[static_cast<std::size_t>(v)])
            .cast<double>();
    EXPECT_LT((moved - surface).norm(), 1e-4) << "landmark " << lm;
  }
  EXPECT_EQ(p.normals, m.normals);
  EXPECT_EQ(p.triangles, m.triangles);
}

TEST(PerturbShape, AnEmptyModelComesBackUnchanged) {
  const HeadModel m;
  EXPECT_TRUE(perturbShape(m, 1.5, 1).vertices.empty());
}

}  // namespace
}  // namespace nasion::phm
