#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "nasion/tracking/calib/Board.hpp"
#include "nasion/tracking/calib/DepthScale.hpp"
#include "nasion/tracking/calib/Detect.hpp"
#include "nasion/tracking/calib/RigCalib.hpp"
#include "nasion/tracking/calib/StereoPair.hpp"
#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Random.hpp"

namespace nasion::calib {
namespace {

using core::Se3;
using core::Vec2;
using core::Vec3;
constexpr double kDeg = std::numbers::pi / 180.0;

core::Intrinsics colorIntrinsics(const char* file) {
  std::ifstream f(std::string(NASION_TEST_DATA_DIR) + "/calibration/" + file);
  std::stringstream s;
  s << f.rdbuf();
  auto cal = core::parseK4aCalibration(s.str(), file);
  EXPECT_TRUE(cal.ok());
  return core::colorModeIntrinsics(cal->color, core::ColorResolution::R1080p).value();
}

// A gaussian from two uniforms (Box-Muller).
double gauss(core::SplitMix64& r) {
  const double u = std::max(r.uniform(), 1e-300), v = r.uniform();
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
}

TEST(Board, ParsesSpecs) {
  auto b = parseBoardSpec("charuco:8x6:40:30");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->kind, BoardKind::Charuco);
  EXPECT_EQ(b->cornerCount(), 35);
  EXPECT_EQ(b->dictionary, "DICT_5X5_100");
  EXPECT_EQ(toString(*b), "charuco:8x6:40:30:DICT_5X5_100");
  auto c = parseBoardSpec("chessboard:9x6:25");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->cornerCount(), 54);
  EXPECT_NEAR(c->corner(10).x(), 50.0, 1e-12);  // col 1, row 1
  EXPECT_NEAR(c->corner(10).y(), 50.0, 1e-12);
  for (const char* bad :
       {"charuco:8x6:40", "charuco:8x6:40:45", "chess:9x6:25", "chessboard:9:25",
        "chessboard:9x6:-1", "charuco:8x6:40:30:DICT_9X9_1", "charuco:20x20:40:30:DICT_4X4_50"}) {
    auto r = parseBoardSpec(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.error().message.find("expected"), std::string::npos) << r.error().message;
  }
}

// A printed board as a camera looking straight at it would see it, on a white margin.
cv::Mat printed(const BoardSpec& b, double pxPerMm, int margin) {
  const BoardImage img = drawBoard(b, pxPerMm);
  cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.gray.data()));
  cv::Mat out;
  cv::copyMakeBorder(m, out, margin, margin, margin, margin, cv::BORDER_CONSTANT, 255);
  cv::GaussianBlur(out, out, cv::Size(5, 5), 0.8);
  return out;
}

void expectCornersAt(const BoardSpec& b, const DetectResult& d, double pxPerMm, int margin,
                     double tolPx) {
  ASSERT_EQ(d.status, DetectStatus::Found) << d.detail;
  for (std::size_t i = 0; i < d.corners.size(); ++i) {
    const Vec3 X = b.corner(d.corners.ids[i]);
    const Vec2 want(X.x() * pxPerMm - 0.5 + margin, X.y() * pxPerMm - 0.5 + margin);
    EXPECT_LT((d.corners.px[i] - want).norm(), tolPx)
        << "corner " << d.corners.ids[i] << " at " << d.corners.px[i].transpose() << " want "
        << want.transpose();
  }
}

TEST(Detect, FindsCharucoAndChessboardCornersWhereTheyArePrinted) {
  for (const char* spec : {"charuco:8x6:40:30", "chessboard:9x6:25"}) {
    const BoardSpec b = parseBoardSpec(spec).value();
    const cv::Mat img = printed(b, 3.0, 40);
    const auto d = detectBoard(b, {img.data, img.cols, img.rows, static_cast<int>(img.step)});
    EXPECT_EQ(static_cast<int>(d.corners.size()), b.cornerCount()) << spec;
    expectCornersAt(b, d, 3.0, 40, 0.1);
  }
}

// On a board whose inner-corner counts differ in parity (9x6) corner 0 is the same physical
// corner at any in-plane rotation of the board (the end squares differ in colour): once it was
// the one nearest the image's top-left, and a pair of views either side of 45 degrees disagreed.
TEST(Detect, AnAsymmetricChessboardsCornerZeroIsTheSameCornerAtAnyRotation) {
  const BoardSpec b = parseBoardSpec("chessboard:9x6:25").value();
  const cv::Mat upright = printed(b, 3.0, 200);
  const Vec3 X0 = b.corner(0);
  const cv::Point2f p0(static_cast<float>(X0.x() * 3.0 - 0.5 + 200),
                       static_cast<float>(X0.y() * 3.0 - 0.5 + 200));
  for (int deg = 0; deg < 360; deg += 30) {
    SCOPED_TRACE(deg);
    const cv::Point2f centre(0.5f * static_cast<float>(upright.cols - 1),
                             0.5f * static_cast<float>(upright.rows - 1));
    const cv::Mat M = cv::getRotationMatrix2D(centre, deg, 1.0);
    cv::Mat img;
    cv::warpAffine(upright, img, M, upright.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 255);
    const auto d = detectBoard(b, {img.data, img.cols, img.rows, static_cast<int>(img.step)});
    ASSERT_EQ(d.status, DetectStatus::Found) << d.detail;
    ASSERT_EQ(d.corners.ids[0], 0);
    const cv::Point2d want(
        M.at<double>(0, 0) * p0.x + M.at<double>(0, 1) * p0.y + M.at<double>(0, 2),
        M.at<double>(1, 0) * p0.x + M.at<double>(1, 1) * p0.y + M.at<double>(1, 2));
    EXPECT_LT(std::hypot(d.corners.px[0].x() - want.x, d.corners.px[0].y() - want.y), 1.0)
        << "corner 0 at " << d.corners.px[0].transpose() << ", printed corner 0 at " << want;
  }
}

// A symmetric chessboard (8x6) either side of the roll where the image's top-left rule flips:
// each view alone puts corner 0 at a different physical corner; agreeChessboardOrder makes the
// pair agree.
TEST(Detect, TwoViewsOfASymmetricChessboardAgreeOnTheirOrder) {
  const BoardSpec b = parseBoardSpec("chessboard:8x6:25").value();
  const cv::Mat upright = printed(b, 3.0, 200);
  const cv::Point2f centre(0.5f * static_cast<float>(upright.cols - 1),
                           0.5f * static_cast<float>(upright.rows - 1));
  struct View {
    BoardCorners corners;
    cv::Mat M;
    // Where corner `id` of this view is on the printed board (back through the rotation).
    Vec2 printedAt(int id) const {
      const auto it = std::find(corners.ids.begin(), corners.ids.end(), id);
      const Vec2& px = corners.px[static_cast<std::size_t>(it - corners.ids.begin())];
      cv::Mat inv;
      cv::invertAffineTransform(M, inv);
      return {inv.at<double>(0, 0) * px.x() + inv.at<double>(0, 1) * px.y() + inv.at<double>(0, 2),
              inv.at<double>(1, 0) * px.x() + inv.at<double>(1, 1) * px.y() + inv.at<double>(1, 2)};
    }
  };
  const auto viewAt = [&](double deg) {
    View v;
    v.M = cv::getRotationMatrix2D(centre, deg, 1.0);
    cv::Mat img;
    cv::warpAffine(upright, img, v.M, upright.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 255);
    const auto d = detectBoard(b, {img.data, img.cols, img.rows, static_cast<int>(img.step)});
    EXPECT_EQ(d.status, DetectStatus::Found) << deg << ": " << d.detail;
    v.corners = d.corners;
    return v;
  };
  // Two views 6 degrees apart across the flip.
  View a = viewAt(0), c;
  double deg = 0;
  for (deg = 6; deg < 180; deg += 6) {
    c = viewAt(deg);
    if ((a.printedAt(0) - c.printedAt(0)).norm() > 50.0) break;
    a = c;
  }
  ASSERT_LT(deg, 180) << "the top-left rule never flipped";
  agreeChessboardOrder(b, a.corners, c.corners);  // without it: the first view's corner 0 is c's 47
  EXPECT_LT((a.printedAt(0) - c.printedAt(0)).norm(), 1.0) << "at " << deg << " deg";
  EXPECT_LT((a.printedAt(47) - c.printedAt(47)).norm(), 1.0);
}

TEST(Detect, CharucoToleratesAPartialBoardAndRefusesAnotherBoard) {
  const BoardSpec b = parseBoardSpec("charuco:8x6:40:30").value();
  const cv::Mat img = printed(b, 3.0, 40);
  // The right 45 % of the board out of view.
  const cv::Mat part = img(cv::Rect(0, 0, img.cols * 55 / 100, img.rows)).clone();
  const auto d = detectBoard(b, {part.data, part.cols, part.rows, static_cast<int>(part.step)});
  EXPECT_GE(d.corners.size(), 12u);
  EXPECT_LT(d.corners.size(), 35u);
  expectCornersAt(b, d, 3.0, 40, 0.1);
  // The SPEC of a smaller board: the markers found have ids it does not have.
  const BoardSpec small = parseBoardSpec("charuco:4x4:40:30").value();
  const auto m = detectBoard(small, {img.data, img.cols, img.rows, static_cast<int>(img.step)});
  EXPECT_EQ(m.status, DetectStatus::Mismatch) << m.detail;
  // A chessboard of other dimensions is not found.
  const BoardSpec cb = parseBoardSpec("chessboard:9x6:25").value();
  const cv::Mat ci = printed(cb, 3.0, 40);
  const BoardSpec other = parseBoardSpec("chessboard:7x5:25").value();
  EXPECT_EQ(detectBoard(other, {ci.data, ci.cols, ci.rows, static_cast<int>(ci.step)}).status,
            DetectStatus::NotFound);
}

struct Scenario {
  core::Intrinsics K[2];
  Se3 ref_T_sub;
  std::vector<Se3> boards;
};

// Board poses a hand would hold in front of the rig: 0.55..1.1 m, tilted up to 35 deg.
Scenario scenario(const BoardSpec& b, int views, std::uint64_t seed) {
  Scenario s;
  s.K[0] = colorIntrinsics("k4a-device-a.json");
  s.K[1] = colorIntrinsics("k4a-device-b.json");
  s.ref_T_sub = Se3(core::expSo3(Vec3(0.4, -0.3, 0.2) * kDeg), Vec3(355.0, 0.6, -0.8));
  core::SplitMix64 r{seed};
  for (int v = 0; v < views; ++v) {
    // Drawn in sequence, in the order gcc evaluated the constructors' (unsequenced) arguments,
    // the last first: the same scenario on every compiler.
    const double rz = r.symmetric() * 15 * kDeg, ry = r.symmetric() * 35 * kDeg,
                 rx = r.symmetric() * 35 * kDeg;
    const Vec3 rot(rx, ry, rz);
    const double cz = 550 + r.uniform() * 550, cy = r.symmetric() * 120,
                 cx = 177.5 + r.symmetric() * 150;
    const Vec3 centre(cx, cy, cz);
    const Se3 centred(core::Quat::Identity(), Vec3(-b.widthMm() / 2, -b.heightMm() / 2, 0));
    s.boards.push_back(Se3(core::expSo3(rot), centre) * centred);
  }
  return s;
}

BoardCorners projectCorners(const BoardSpec& b, const core::Intrinsics& K, const Se3& cam_T_board,
                            double noisePx, core::SplitMix64& r) {
  BoardCorners c;
  for (int id = 0; id < b.cornerCount(); ++id) {
    Vec2 uv;
    if (!core::project(K, cam_T_board * b.corner(id), uv)) continue;
    if (uv.x() < 0 || uv.y() < 0 || uv.x() > K.width - 1 || uv.y() > K.height - 1) continue;
    c.ids.push_back(id);
    const double ny = gauss(r), nx = gauss(r);  // in sequence (gcc's order), as above
    c.px.push_back(uv + noisePx * Vec2(nx, ny));
  }
  return c;
}

std::vector<RigView> observe(const BoardSpec& b, const Scenario& s, double noisePx,
                             std::uint64_t seed) {
  core::SplitMix64 r{seed};
  std::vector<RigView> views;
  for (std::size_t v = 0; v < s.boards.size(); ++v) {
    RigView rv;
    rv.tUs = static_cast<std::int64_t>(v) * 33'333;
    rv.cam[0] = projectCorners(b, s.K[0], s.boards[v], noisePx, r);
    rv.cam[1] = projectCorners(b, s.K[1], s.ref_T_sub.inverse() * s.boards[v], noisePx, r);
    views.push_back(rv);
  }
  return views;
}

double rotationErrorDeg(const Se3& a, const Se3& b) {
  return core::logSo3(a.rotation() * b.rotation().inverse()).norm() / kDeg;
}

TEST(RigCalib, RecoversTheExtrinsicFromNoisyCornersWithOutliersAndPartialBoards) {
  const BoardSpec b = parseBoardSpec("charuco:8x6:40:30").value();
  const Scenario s = scenario(b, 30, 7);
  auto views = observe(b, s, 0.2, 11);
  core::SplitMix64 r{3};
  // Partial boards: a third of the views lose a random half of their corners in one camera.
  for (std::size_t v = 0; v < views.size(); v += 3) {
    BoardCorners& c = views[v].cam[v % 2];
    BoardCorners kept;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (r.uniform() < 0.5) continue;
      kept.ids.push_back(c.ids[i]);
      kept.px.push_back(c.px[i]);
    }
    c = kept;
  }
  // Outlier corners (a detector's mismatch) and one view whose subordinate image is off by 6 px
  // (a frame from another instant).
  for (std::size_t v = 1; v < views.size(); v += 5) views[v].cam[1].px[2] += Vec2(25, -14);
  for (auto& p : views[4].cam[1].px) p += Vec2(6, 0);
  // One view the subordinate missed.
  views[8].cam[1] = {};
  views[8].missing[1] = "not found: no DICT_5X5_100 markers";

  const RigCalibResult res = calibrateRig(b, views, s.K);
  ASSERT_TRUE(res.ok()) << res.message;
  const double dt = (res.ref_T_sub.translation() - s.ref_T_sub.translation()).norm();
  const double dr = rotationErrorDeg(res.ref_T_sub, s.ref_T_sub);
  EXPECT_LT(dt, 0.3);  // the targets: 0.3 mm, 0.03 deg
  EXPECT_LT(dr, 0.03);
  EXPECT_NEAR(res.rmsPx, 0.2 * std::sqrt(2.0), 0.05);  // 0.2 px per axis
  EXPECT_EQ(res.viewsUsed, 28);
  for (std::size_t v = 0; v < res.views.size(); ++v) {
    if (!res.views[v].used && v != 4 && v != 8) ADD_FAILURE() << v << ": " << res.views[v].reason;
  }
  EXPECT_FALSE(res.views[4].used);
  EXPECT_NE(res.views[4].reason.find("reprojection RMS"), std::string::npos);
  EXPECT_FALSE(res.views[8].used);
  EXPECT_NE(res.views[8].reason.find("subordinate: not found"), std::string::npos);
  EXPECT_GE(res.views[1].outlierCorners, 1);
  // The covariance is honest: the true error within 4 sigma on each translation axis, sigmas small.
  for (int i = 0; i < 3; ++i) {
    const double e = res.ref_T_sub.translation()[i] - s.ref_T_sub.translation()[i];
    EXPECT_LT(std::abs(e), 4 * res.sigma[i] + 1e-3) << i;
    EXPECT_LT(res.sigma[i], 0.2);
    EXPECT_GT(res.sigma[i], 0.0);
  }
  const Vec3 phi = core::logSo3(res.ref_T_sub.rotation() * s.ref_T_sub.rotation().inverse());
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(phi[i]), 4 * res.sigma[3 + i] + 1e-6) << i;
  EXPECT_GT(res.coverage[0], 0.15);
  EXPECT_GT(res.depthMaxMm - res.depthMinMm, 200);
}

TEST(RigCalib, IsExactOnNoiseFreeChessboardCorners) {
  const BoardSpec b = parseBoardSpec("chessboard:9x6:25").value();
  const Scenario s = scenario(b, 12, 21);
  const auto views = observe(b, s, 0.0, 1);
  const RigCalibResult res = calibrateRig(b, views, s.K);
  ASSERT_TRUE(res.ok()) << res.message;
  EXPECT_LT((res.ref_T_sub.translation() - s.ref_T_sub.translation()).norm(), 1e-4);
  EXPECT_LT(rotationErrorDeg(res.ref_T_sub, s.ref_T_sub), 1e-5);
  EXPECT_LT(res.rmsPx, 1e-3);
}

TEST(RigCalib, RefusesTooFewViewsAndDegenerateCoverage) {
  const BoardSpec b = parseBoardSpec("charuco:8x6:40:30").value();
  Scenario s = scenario(b, 9, 5);
  RigCalibResult res = calibrateRig(b, observe(b, s, 0.2, 2), s.K);
  EXPECT_EQ(res.status, RigCalibStatus::TooFewViews);
  EXPECT_NE(res.message.find("9 synchronous views"), std::string::npos) << res.message;
  EXPECT_NE(res.message.find("record longer"), std::string::npos);

  // 15 views of one pose, slid sideways: one distance, one orientation.
  Scenario flat = scenario(b, 1, 5);
  for (int v = 1; v < 15; ++v)
    flat.boards.push_back(Se3(core::Quat::Identity(), Vec3(4.0 * v, 2.0 * v, 0)) * flat.boards[0]);
  res = calibrateRig(b, observe(b, flat, 0.2, 3), flat.K);
  EXPECT_EQ(res.status, RigCalibStatus::DegenerateCoverage);
  EXPECT_NE(res.message.find("one distance"), std::string::npos) << res.message;

  // At several distances but all with one orientation.
  Scenario tiltless = scenario(b, 1, 5);
  for (int v = 1; v < 15; ++v)
    tiltless.boards.push_back(Se3(core::Quat::Identity(), Vec3(0, 0, 25.0 * v)) *
                              tiltless.boards[0]);
  res = calibrateRig(b, observe(b, tiltless, 0.2, 3), tiltless.K);
  EXPECT_EQ(res.status, RigCalibStatus::DegenerateCoverage);
  EXPECT_NE(res.message.find("one orientation"), std::string::npos) << res.message;
}

// Image-pair mode on corners of two ordinary cameras (OpenCV's model), projected by OpenCV.
// A device's color and depth models, and the depth image of a board plane (z along the depth
// camera's axis, mm; 2 mm of noise) as the depth camera sees it.
struct BoardDevice {
  core::DeviceCalibration cal;
  core::Intrinsics color, depth;
  BoardDevice() {
    std::ifstream f(std::string(NASION_TEST_DATA_DIR) + "/calibration/k4a-device-a.json");
    std::stringstream s;
    s << f.rdbuf();
    cal = core::parseK4aCalibration(s.str(), "k4a-device-a.json").value();
    color = core::colorModeIntrinsics(cal.color, core::ColorResolution::R1080p).value();
    depth = core::depthModeIntrinsics(cal.depth, core::DepthMode::NfovUnbinned).value();
  }
  std::vector<std::uint16_t> renderPlane(const Se3& color_T_board, std::uint64_t seed) const {
    const Se3 depth_T_board = cal.color_T_depth().inverse() * color_T_board;
    const Vec3 n = depth_T_board.rotationMatrix().col(2);
    const double nt = n.dot(depth_T_board.translation());
    std::vector<std::uint16_t> img(static_cast<std::size_t>(depth.width) * depth.height, 0);
    core::SplitMix64 rng{seed};
    for (int v = 0; v < depth.height; ++v) {
      for (int u = 0; u < depth.width; ++u) {
        Vec2 xy;
        if (!core::unprojectNormalized(depth, Vec2(u, v), xy)) continue;
        const Vec3 ray(xy.x(), xy.y(), 1.0);
        const double z = nt / n.dot(ray);
        if (z > 0)
          img[static_cast<std::size_t>(v) * depth.width + u] =
              static_cast<std::uint16_t>(std::lround(z + 2.0 * gauss(rng)));
      }
    }
    return img;
  }
};

// The board's corners in the color image at color_T_board (no noise).
BoardCorners cornersAt(const BoardSpec& b, const core::Intrinsics& K, const Se3& color_T_board) {
  BoardCorners c;
  for (int id = 0; id < b.cornerCount(); ++id) {
    Vec2 uv;
    if (!core::project(K, color_T_board * b.corner(id), uv)) continue;
    c.ids.push_back(id);
    c.px.push_back(uv);
  }
  return c;
}

// A SPEC with the right square size agrees with the depth camera; one 5 % too small is refused
// and says the size the depth measures; 2 % is a warning; too few views is no verdict.
TEST(DepthScale, AWrongSquareSizeDisagreesWithTheDepthCamera) {
  const BoardDevice dev;
  const BoardSpec truth = parseBoardSpec("charuco:8x6:40:30").value();
  DepthView dv;
  dv.K = dev.depth;
  dv.depth_T_color = dev.cal.color_T_depth().inverse();
  for (const double specMm : {40.0, 38.0, 39.2}) {
    SCOPED_TRACE(specMm);
    BoardSpec spec = truth;
    spec.squareMm = specMm;
    spec.markerMm = 30.0 * specMm / 40.0;
    std::vector<double> ratios;
    for (int k = 0; k < 8; ++k) {
      const Se3 color_T_board(core::expSo3(Vec3(0.2 * std::sin(k), 0.3 * std::cos(k), 0.1)),
                              Vec3(-170 + 10 * k, -110, 600 + 40 * k));
      const std::vector<std::uint16_t> img = dev.renderPlane(color_T_board, 11 + k);
      dv.mm = img.data();
      const BoardCorners c = cornersAt(truth, dev.color, color_T_board);
      double ratio = 0;
      ASSERT_TRUE(boardDepthRatio(spec, c, dev.color, dv, ratio)) << k;
      EXPECT_NEAR(ratio, 40.0 / specMm, 0.004) << k;
      ratios.push_back(ratio);
    }
    const ScaleVerdict v = judgeBoardScale(spec, ratios);
    EXPECT_EQ(v.views, 8);
    EXPECT_NEAR(v.measuredSquareMm, 40.0, 0.15);
    EXPECT_EQ(v.refuse, specMm == 38.0) << v.message;
    EXPECT_EQ(v.warn, specMm == 39.2) << v.message;
    if (specMm != 40.0) {
      EXPECT_NE(v.message.find("give that SPEC"), std::string::npos);
    }
    EXPECT_NE(v.message.find("squares are about"), std::string::npos) << v.message;
  }
  const double few[] = {1.05, 1.05};
  const ScaleVerdict none = judgeBoardScale(truth, few);
  EXPECT_FALSE(none.refuse || none.warn);
  EXPECT_NE(none.message.find("not checked"), std::string::npos);
  double ratio = 0;
  dv.mm = nullptr;
  EXPECT_FALSE(boardDepthRatio(
      truth, cornersAt(truth, dev.color, Se3(core::Quat::Identity(), Vec3(-170, -110, 700))),
      dev.color, dv, ratio))
      << "no depth image";
}

TEST(StereoPair, RecoversBothCamerasAndTheExtrinsic) {
  const BoardSpec b = parseBoardSpec("chessboard:9x6:25").value();
  const cv::Matx33d K(800, 0, 639.5, 0, 805, 359.5, 0, 0, 1);
  const cv::Vec<double, 5> D(-0.12, 0.05, 0.001, -0.0005, 0.0);
  const cv::Matx33d K2(790, 0, 645, 0, 792, 355, 0, 0, 1);
  const cv::Vec<double, 5> D2(-0.10, 0.03, -0.0008, 0.0004, 0.0);
  const Se3 right_T_left(core::expSo3(Vec3(0.5, -3.0, 0.3) * kDeg), Vec3(-120.0, 1.5, 2.0));
  const Scenario s = scenario(b, 20, 9);
  core::SplitMix64 r{4};
  std::vector<std::array<BoardCorners, 2>> pairs;
  for (const Se3& board : s.boards) {
    std::array<BoardCorners, 2> pr;
    const Se3 left_T_board = Se3(core::Quat::Identity(), Vec3(-177.5, 0, 0)) * board;
    for (int c = 0; c < 2; ++c) {
      const Se3 T = c == 0 ? left_T_board : right_T_left * left_T_board;
      std::vector<cv::Point3d> obj;
      for (int id = 0; id < b.cornerCount(); ++id) {
        const Vec3 p = T * b.corner(id);
        obj.emplace_back(p.x(), p.y(), p.z());
      }
      std::vector<cv::Point2d> img;
      cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), c == 0 ? K : K2,
                        c == 0 ? D : D2, img);
      for (int id = 0; id < b.cornerCount(); ++id) {
        const auto& p = img[static_cast<std::size_t>(id)];
        if (p.x < 0 || p.y < 0 || p.x > 1279 || p.y > 719) continue;
        pr[static_cast<std::size_t>(c)].ids.push_back(id);
        const double ny = gauss(r), nx = gauss(r);  // in sequence (gcc's order), as above
        pr[static_cast<std::size_t>(c)].px.push_back(Vec2(p.x, p.y) + 0.1 * Vec2(nx, ny));
      }
    }
    pairs.push_back(pr);
  }
  const StereoPairResult res = calibrateStereoPair(b, pairs, 1280, 720);
  ASSERT_TRUE(res.ok) << res.message;
  EXPECT_LT(res.rmsPx, 0.2);
  EXPECT_NEAR(res.left.fx, 800, 4.0);
  EXPECT_NEAR(res.right.fx, 790, 4.0);
  EXPECT_NEAR(res.T_mm.norm(), right_T_left.translation().norm(),
              0.005 * right_T_left.translation().norm());
  EXPECT_LT(core::logSo3(core::Quat(res.R) * right_T_left.rotation().inverse()).norm() / kDeg, 0.1);
  // Too few pairs: refused with what to do.
  pairs.resize(3);
  const StereoPairResult few = calibrateStereoPair(b, pairs, 1280, 720);
  EXPECT_FALSE(few.ok);
  EXPECT_NE(few.message.find("take more pairs"), std::string::npos);
}

}  // namespace
}  // namespace nasion::calib
