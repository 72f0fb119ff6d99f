// The Kinect camera model against OpenCV's rational model, the SDK's validity rules, round trips
// over every mode's whole image, and its analytic Jacobians.
#include "nasion/tracking/core/CameraModel.hpp"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <vector>

#include "TestData.hpp"
#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

using test::matricesNear;
using test::numericJacobian;

DeviceCalibration fixture(const char* name) {
  auto cal = parseK4aCalibration(test::readData(std::string("calibration/") + name), name);
  EXPECT_TRUE(cal.ok()) << (cal.ok() ? "" : cal.error().message);
  return *cal;
}

// Every mode of both fixture devices, in pixels.
std::vector<std::pair<std::string, Intrinsics>> allModes() {
  std::vector<std::pair<std::string, Intrinsics>> out;
  for (const char* dev : {"k4a-device-a.json", "k4a-device-b.json"}) {
    const DeviceCalibration cal = fixture(dev);
    for (DepthMode m : kAllDepthModes) {
      out.emplace_back(std::string(dev) + " depth " + toString(m),
                       *depthModeIntrinsics(cal.depth, m));
    }
    for (ColorResolution r : kAllColorResolutions) {
      out.emplace_back(std::string(dev) + " color " + toString(r),
                       *colorModeIntrinsics(cal.color, r));
    }
  }
  return out;
}

TEST(CameraModel, MatchesOpenCvRationalModel) {
  for (const auto& mode : allModes()) {
    // Named references, not a structured binding: clang 14 cannot capture one in a lambda.
    const std::string& name = mode.first;
    const Intrinsics& K = mode.second;
    const cv::Matx33d cameraMatrix(K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
    // OpenCV's order: k1, k2, p1, p2, k3, k4, k5, k6 (rational model).
    const std::vector<double> dist = {K.k1, K.k2, K.p1, K.p2, K.k3, K.k4, K.k5, K.k6};
    std::vector<cv::Point3d> pts;
    std::vector<Vec2> ours;
    while (pts.size() < 2000) {
      // Points in front of the camera spread over the field of view, 0.3-2 m away.
      const Vec3 p(test::uniform(-1.2, 1.2), test::uniform(-1.0, 1.0), 1.0);
      const Vec3 P = p * test::uniform(300.0, 2000.0);
      Vec2 uv;
      if (!project(K, P, uv)) continue;
      pts.emplace_back(P.x(), P.y(), P.z());
      ours.push_back(uv);
    }
    std::vector<cv::Point2d> ref;
    cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cameraMatrix, dist, ref);
    double maxErr = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      maxErr = std::max(maxErr, (ours[i] - Vec2(ref[i].x, ref[i].y)).norm());
    }
    EXPECT_LT(maxErr, 1e-9) << name;
  }
}

TEST(CameraModel, ValidityRulesAreTheSdks) {
  Intrinsics K;
  K.fx = K.fy = 500.0;
  K.cx = 320.0;
  K.cy = 288.0;
  K.metricRadius = 1.0;
  Vec2 uv;
  EXPECT_FALSE(project(K, Vec3(0, 0, 0), uv));      // z = 0
  EXPECT_FALSE(project(K, Vec3(0, 0, -100), uv));   // behind the camera
  EXPECT_TRUE(project(K, Vec3(99, 0, 100), uv));    // r = 0.99 < 1
  EXPECT_FALSE(project(K, Vec3(101, 0, 100), uv));  // r = 1.01 > metric radius
  EXPECT_FALSE(project(K, Vec3(std::nan(""), 0, 100), uv));
  Vec3 p;
  EXPECT_FALSE(unproject(K, Vec2(320, 288), 0.0, p));  // depth 0 means invalid, as in the SDK
  EXPECT_TRUE(unproject(K, Vec2(320, 288), 500.0, p));
  EXPECT_TRUE(matricesNear(p, Vec3(0, 0, 500.0), 1e-12));
}

TEST(CameraModel, UnprojectFailsOutsideTheMetricRadius) {
  Intrinsics K;
  K.fx = K.fy = 100.0;
  K.cx = K.cy = 0.0;
  K.metricRadius = 1.0;
  Vec2 xy;
  EXPECT_TRUE(unprojectNormalized(K, Vec2(90, 0), xy));
  EXPECT_FALSE(unprojectNormalized(K, Vec2(150, 0), xy));
}

TEST(CameraModel, Rational6ktDropsTheFactorTwoOnCrossTerms) {
  Intrinsics K;
  K.fx = K.fy = 1.0;
  K.p1 = 0.01;
  K.p2 = 0.02;
  const Vec2 xy(0.3, -0.2);
  Vec2 bc, r6;
  ASSERT_TRUE(projectNormalized(K, xy, bc));
  K.model = LensModel::Rational6kt;
  ASSERT_TRUE(projectNormalized(K, xy, r6));
  const double xyp = xy.x() * xy.y();
  EXPECT_NEAR(bc.x() - r6.x(), xyp * K.p1, 1e-15);
  EXPECT_NEAR(bc.y() - r6.y(), xyp * K.p2, 1e-15);
}

TEST(CameraModel, UnprojectProjectRoundTripOverEveryModesWholeImage) {
  for (const auto& mode : allModes()) {
    // Named references, not a structured binding: clang 14 cannot capture one in a lambda.
    const std::string& name = mode.first;
    const Intrinsics& K = mode.second;
    // Every pixel centre on a 2-pixel lattice plus the last row and column: the whole image.
    long valid = 0, total = 0;
    double maxErr = 0.0;
    auto visit = [&](int u, int v) {
      ++total;
      const Vec2 uv(u, v);
      Vec3 p;
      if (!unproject(K, uv, 1000.0, p)) return;
      ++valid;
      Vec2 back;
      ASSERT_TRUE(project(K, p, back)) << name << " at " << u << "," << v;
      maxErr = std::max(maxErr, (back - uv).norm());
    };
    for (int v = 0; v < K.height; v += 2) {
      for (int u = 0; u < K.width; u += 2) visit(u, v);
      visit(K.width - 1, v);
    }
    for (int u = 0; u < K.width; u += 2) visit(u, K.height - 1);
    EXPECT_LT(maxErr, 1e-6) << name;
    // NFOV and color images lie inside the lens' metric radius: every pixel must unproject. The
    // WFOV images' corners are outside the 120-degree circle, as on the device.
    const bool wfov =
        name.find("WFOV") != std::string::npos || name.find("PASSIVE_IR") != std::string::npos;
    const double fraction = static_cast<double>(valid) / static_cast<double>(total);
    if (wfov) {
      EXPECT_GT(fraction, 0.75) << name;
    } else {
      EXPECT_EQ(valid, total) << name;
    }
  }
}

TEST(CameraModel, ProjectionJacobiansMatchNumerical) {
  for (const auto& mode : allModes()) {
    // Named references, not a structured binding: clang 14 cannot capture one in a lambda.
    const std::string& name = mode.first;
    const Intrinsics& K = mode.second;
    for (int i = 0; i < 50; ++i) {
      const Vec3 P(test::uniform(-400, 400), test::uniform(-300, 300), test::uniform(400, 1500));
      Vec2 uv;
      Mat23 J;
      if (!project(K, P, uv, &J)) continue;
      const auto num = numericJacobian<2, 3>(
          [&](const Vec3& d) {
            Vec2 out;
            project(K, P + d, out);
            return out;
          },
          1e-4);
      EXPECT_TRUE(matricesNear(J, num, 1e-6)) << name;

      const Vec2 xy(P.x() / P.z(), P.y() / P.z());
      Mat2 Jxy;
      ASSERT_TRUE(projectNormalized(K, xy, uv, &Jxy));
      const auto numXy = numericJacobian<2, 2>(
          [&](const Vec2& d) {
            Vec2 out;
            projectNormalized(K, xy + d, out);
            return out;
          },
          1e-7);
      EXPECT_TRUE(matricesNear(Jxy, numXy, 1e-6)) << name;
    }
  }
}

}  // namespace
}  // namespace nasion::core
