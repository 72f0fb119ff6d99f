// The synthetic calibration board: rendered corners where the lens model puts them, and the
// image-pair calibration (tracking/calib/StereoPair.hpp) on rendered pairs of two ordinary cameras.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "nasion/sim/session/CalibrationSession.hpp"
#include "nasion/tracking/calib/Detect.hpp"
#include "nasion/tracking/calib/StereoPair.hpp"

namespace nasion::sim {
namespace {

using core::Se3;
using core::Vec3;
constexpr double kDeg = std::numbers::pi / 180.0;

// An ordinary 640x480 camera in OpenCV's model (k1, k2, p1, p2, k3).
core::Intrinsics pinhole(double f, double k1, double k2, double p1, double p2) {
  core::Intrinsics K;
  K.fx = f;
  K.fy = f * 1.002;
  K.cx = 321.3;
  K.cy = 238.7;
  K.k1 = k1;
  K.k2 = k2;
  K.p1 = p1;
  K.p2 = p2;
  K.width = 640;
  K.height = 480;
  return K;
}

TEST(CalibrationBoard, RenderedPairsCalibrateToTheTruth) {
  const calib::BoardSpec b = calib::parseBoardSpec("chessboard:9x6:25").value();
  const core::Intrinsics K[2] = {pinhole(560, -0.12, 0.04, 0.0008, -0.0004),
                                 pinhole(575, -0.09, 0.02, -0.0005, 0.0006)};
  const Se3 right_T_left(core::expSo3(Vec3(0.4, -4.0, 0.6) * kDeg), Vec3(-150.0, 1.0, 3.0));
  SensorOptions sensor;
  std::vector<std::array<calib::BoardCorners, 2>> pairs;
  double worstPx = 0, sumSq = 0;
  int corners = 0;
  for (int v = 0; v < 14; ++v) {
    const double a = v * 0.9;
    const Se3 left_T_board =
        Se3(core::expSo3(Vec3(25 * std::sin(a), 25 * std::cos(1.3 * a), 10 * std::sin(0.7 * a)) *
                         kDeg),
            Vec3(75 + 60 * std::sin(1.7 * a), 30 * std::cos(a), 520 + 120 * std::sin(0.5 * a))) *
        Se3(core::Quat::Identity(), Vec3(-b.widthMm() / 2, -b.heightMm() / 2, 0));
    std::array<calib::BoardCorners, 2> pr;
    for (int c = 0; c < 2; ++c) {
      const Se3 T = c == 0 ? left_T_board : right_T_left * left_T_board;
      const auto gray = renderBoardImage(K[c], T, b, 20.0, sensor, 100 + v * 2 + c);
      const auto d = calib::detectBoard(b, {gray.data(), 640, 480, 640});
      if (d.status != calib::DetectStatus::Found) continue;
      // The render puts every corner where the lens model projects it.
      for (std::size_t i = 0; i < d.corners.size(); ++i) {
        core::Vec2 uv;
        ASSERT_TRUE(core::project(K[c], T * b.corner(d.corners.ids[i]), uv));
        worstPx = std::max(worstPx, (uv - d.corners.px[i]).norm());
        sumSq += (uv - d.corners.px[i]).squaredNorm();
        ++corners;
      }
      pr[static_cast<std::size_t>(c)] = d.corners;
    }
    pairs.push_back(pr);
  }
  const double rms = std::sqrt(sumSq / std::max(corners, 1));
  std::printf(
      "[ figure ] rendered chessboard corners (640x480, noise on): RMS %.3f px, worst %.3f px "
      "from their projection\n",
      rms, worstPx);
  EXPECT_LT(rms, 0.1);
  EXPECT_LT(worstPx, 0.5);
  const calib::StereoPairResult r = calib::calibrateStereoPair(b, pairs, 640, 480);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_GE(r.viewsUsed, 10);
  const double baseline = right_T_left.translation().norm();
  const double rotErr =
      core::logSo3(core::Quat(r.R) * right_T_left.rotation().conjugate()).norm() / kDeg;
  std::printf(
      "[ figure ] image pairs: %d used, RMS %.3f px, baseline %.3f mm (truth %.3f), rotation "
      "error %.4f deg, fx %.2f / %.2f (truth %.2f / %.2f)\n",
      r.viewsUsed, r.rmsPx, r.T_mm.norm(), baseline, rotErr, r.left.fx, r.right.fx, K[0].fx,
      K[1].fx);
  EXPECT_LT(r.rmsPx, 0.3);
  EXPECT_NEAR(r.T_mm.norm(), baseline, 0.005 * baseline);
  EXPECT_LT(rotErr, 0.1);
  EXPECT_NEAR(r.left.fx, K[0].fx, 0.005 * K[0].fx);
  EXPECT_NEAR(r.right.fx, K[1].fx, 0.005 * K[1].fx);
}

TEST(CalibrationBoard, HandMotionStaysInTheSharedViewAtSeveralDistancesAndTilts) {
  const calib::BoardSpec b = calib::parseBoardSpec(calib::kDefaultBoard).value();
  double zMin = 1e9, zMax = 0, tiltMax = 0;
  for (double t = 0; t < kCalibrationDurationS; t += 0.1) {
    const Se3 T = calibrationBoardPose(b, 1, t);
    const Vec3 c = T * Vec3(b.widthMm() / 2, b.heightMm() / 2, 0);
    zMin = std::min(zMin, c.z());
    zMax = std::max(zMax, c.z());
    EXPECT_GT(c.x(), 0);
    EXPECT_LT(c.x(), 355);
    tiltMax = std::max(tiltMax, std::acos(T.rotationMatrix()(2, 2)) / kDeg);
  }
  EXPECT_GT(zMax - zMin, 300);
  EXPECT_GT(tiltMax, 20);
  EXPECT_LT(tiltMax, 45);
}

}  // namespace
}  // namespace nasion::sim
