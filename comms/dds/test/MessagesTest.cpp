#include "nasion/comms/Messages.hpp"

#include <gtest/gtest.h>

namespace nasion::comms {
namespace {

using core::Mat6;
using core::Se3;
using core::Vec3;
using core::Vec6;

// ROS's pose error of a perturbed pose Exp(d) * T: position difference (m) and the rotation
// vector of R(Exp(d) T) R(T)^T (rad), both in the parent frame.
Vec6 rosError(const Se3& T, const Vec6& d) {
  const Se3 P = Se3::exp(d) * T;
  Vec6 e;
  e << (P.translation() - T.translation()) / 1000.0,
      core::logSo3(P.rotation() * T.rotation().conjugate());
  return e;
}

TEST(RosCovariance, IsTheLinearisedMapOfOurTangentSpace) {
  const Se3 T(core::expSo3(Vec3(0.2, -0.4, 0.1)), Vec3(35.0, -20.0, 710.0));
  // A = d(rosError)/d(delta), numerically; then Sigma_ros must equal A Sigma A^T.
  Mat6 A;
  const double h = 1e-6;
  for (int i = 0; i < 6; ++i) {
    Vec6 d = Vec6::Zero();
    d(i) = h;
    A.col(i) = (rosError(T, d) - rosError(T, -d)) / (2 * h);
  }
  Mat6 sigma = Mat6::Zero();
  sigma.diagonal() << 0.3, 0.2, 0.5, 1e-5, 2e-5, 4e-6;
  sigma(0, 4) = sigma(4, 0) = 1e-4;
  const Mat6 expected = A * sigma * A.transpose();
  const auto got = rosCovariance(T, sigma);
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      EXPECT_NEAR(got[static_cast<std::size_t>(r * 6 + c)], expected(r, c),
                  1e-12 + 1e-6 * std::abs(expected(r, c)))
          << r << "," << c;
    }
  }
}

TEST(RosCovariance, PureTranslationNoiseOnlyChangesUnits) {
  Mat6 sigma = Mat6::Zero();
  sigma.diagonal() << 4.0, 9.0, 1.0, 0, 0, 0;
  const auto got = rosCovariance(Se3(core::Quat::Identity(), Vec3(0, 0, 700)), sigma);
  EXPECT_DOUBLE_EQ(got[0], 4e-6);
  EXPECT_DOUBLE_EQ(got[7], 9e-6);
  EXPECT_DOUBLE_EQ(got[14], 1e-6);
  EXPECT_DOUBLE_EQ(got[35], 0.0);
}

TEST(Messages, TextFieldsTruncateAndTerminate) {
  char buf[5];
  setText(buf, "nasion_ref");
  EXPECT_STREQ(buf, "nasi");
  setText(buf, nullptr);
  EXPECT_STREQ(buf, "");
  EXPECT_STREQ(toString(TrackingStatus::DegradedStereoOnly), "DEGRADED_STEREO_ONLY");
}

}  // namespace
}  // namespace nasion::comms
