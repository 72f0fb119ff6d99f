#include "nasion/tracking/core/Interpolation.hpp"

#include <gtest/gtest.h>

#include <array>
#include <random>

#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

using test::posesNear;
using test::randomSe3;

TEST(Interpolation, EndpointsAreTheTimedPoses) {
  for (int i = 0; i < 200; ++i) {
    const TimedPose a{1'000'000, randomSe3()};
    const TimedPose b{1'033'333, randomSe3()};
    EXPECT_TRUE(posesNear(*interpolatePose(a, b, a.tUs), a.pose, 1e-12, 1e-12));
    EXPECT_TRUE(posesNear(*interpolatePose(a, b, b.tUs), b.pose, 1e-9, 1e-12));
  }
}

TEST(Interpolation, MidpointHalvesRotationAndTranslation) {
  const Vec3 axis = Vec3(0.2, 1.0, -0.3).normalized();
  const TimedPose a{0, Se3(expSo3(axis * 0.1), Vec3(0, 0, 700))};
  const TimedPose b{100, Se3(expSo3(axis * 0.5), Vec3(20, -10, 760))};
  const auto mid = interpolatePose(a, b, 50);
  ASSERT_TRUE(mid.has_value());
  EXPECT_TRUE(posesNear(*mid, Se3(expSo3(axis * 0.3), Vec3(10, -5, 730)), 1e-12, 1e-14));
  const auto quarter = interpolatePose(a, b, 25);
  EXPECT_TRUE(posesNear(*quarter, Se3(expSo3(axis * 0.2), Vec3(5, -2.5, 715)), 1e-12, 1e-14));
}

TEST(Interpolation, ExtrapolationIsBoundedAndFollowsTheGeodesic) {
  const Vec3 axis = Vec3::UnitZ();
  const TimedPose a{0, Se3(expSo3(axis * 0.0), Vec3(0, 0, 0))};
  const TimedPose b{100, Se3(expSo3(axis * 0.2), Vec3(10, 0, 0))};
  EXPECT_FALSE(interpolatePose(a, b, 150).has_value());  // no extrapolation allowed by default
  EXPECT_FALSE(interpolatePose(a, b, -1).has_value());
  const auto ahead = interpolatePose(a, b, 150, 50);
  ASSERT_TRUE(ahead.has_value());
  EXPECT_TRUE(posesNear(*ahead, Se3(expSo3(axis * 0.3), Vec3(15, 0, 0)), 1e-12, 1e-14));
  EXPECT_FALSE(interpolatePose(a, b, 151, 50).has_value());
  EXPECT_FALSE(interpolatePose(b, a, 50).has_value());  // b must be later than a
  EXPECT_FALSE(interpolatePose(a, TimedPose{0, b.pose}, 0).has_value());
}

TEST(Interpolation, SlerpTakesTheShortestArc) {
  const Quat qa = expSo3(Vec3(0, 0, 0.1));
  Quat qb = expSo3(Vec3(0, 0, 0.3));
  qb.coeffs() = -qb.coeffs();  // same rotation, other hemisphere
  const Quat mid = slerp(qa, qb, 0.5);
  EXPECT_NEAR(std::abs(mid.dot(expSo3(Vec3(0, 0, 0.2)))), 1.0, 1e-14);
}

TEST(RotationAveraging, SymmetricSetAveragesToItsCentre) {
  const Quat centre = expSo3(Vec3(0.4, -0.2, 1.1));
  for (int i = 0; i < 50; ++i) {
    const Vec3 d = test::randomRotationVector(0.5);
    std::array<Quat, 4> q = {centre * expSo3(d), centre * expSo3(-d), centre * expSo3(d * 0.2),
                             centre * expSo3(-d * 0.2)};
    q[1].coeffs() = -q[1].coeffs();  // the sign of each sample must not matter
    const std::array<double, 4> w = {1.0, 1.0, 3.0, 3.0};
    const auto avg = averageRotations(q, w);
    ASSERT_TRUE(avg.has_value());
    EXPECT_LT(logSo3(centre.conjugate() * *avg).norm(), 1e-12);
  }
}

TEST(RotationAveraging, WeightsSelectAndNoiseAverages) {
  const Quat a = expSo3(Vec3(0.1, 0.2, 0.3));
  const Quat b = expSo3(Vec3(-0.5, 0.0, 0.9));
  const std::array<Quat, 2> q = {a, b};
  const std::array<double, 2> onlyA = {1.0, 0.0};
  EXPECT_LT(logSo3(a.conjugate() * *averageRotations(q, onlyA)).norm(), 1e-12);

  // 2000 samples with 2 degrees of isotropic noise around a truth: the mean lands within 0.1 deg.
  const Quat truth = expSo3(Vec3(-0.3, 0.7, 0.2));
  std::normal_distribution<double> n(0.0, 2.0 * M_PI / 180.0);
  std::vector<Quat> samples;
  std::vector<double> w;
  for (int i = 0; i < 2000; ++i) {
    samples.push_back(truth * expSo3(Vec3(n(test::rng()), n(test::rng()), n(test::rng()))));
    w.push_back(1.0);
  }
  EXPECT_LT(logSo3(truth.conjugate() * *averageRotations(samples, w)).norm(), 0.1 * M_PI / 180.0);
}

TEST(RotationAveraging, RejectsBadInput) {
  const std::array<Quat, 2> q = {Quat::Identity(), Quat::Identity()};
  const std::array<double, 2> zero = {0.0, 0.0};
  const std::array<double, 2> negative = {1.0, -1.0};
  const std::array<double, 1> short1 = {1.0};
  EXPECT_FALSE(averageRotations(q, zero).has_value());
  EXPECT_FALSE(averageRotations(q, negative).has_value());
  EXPECT_FALSE(averageRotations(q, short1).has_value());
  EXPECT_FALSE(averageRotations({}, {}).has_value());
}

}  // namespace
}  // namespace nasion::core
