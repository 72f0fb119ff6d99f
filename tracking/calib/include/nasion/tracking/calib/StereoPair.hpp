// Stereo calibration of two ordinary cameras from image pairs of a board: both cameras'
// intrinsics in OpenCV's model (fx, fy, cx, cy; k1, k2, p1, p2, k3) and the extrinsic as OpenCV's
// stereoCalibrate defines it (x_right = R x_left + T). Each camera is first calibrated alone
// (cv::calibrateCamera), then both and the extrinsic jointly (cv::stereoCalibrate from those
// guesses), on the corners both images of a pair share.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "nasion/tracking/calib/Board.hpp"
#include "nasion/tracking/calib/Detect.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::calib {

struct PinholeCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> dist{};  // k1, k2, p1, p2, k3
};

struct StereoPairResult {
  bool ok = false;
  std::string message;  // why not
  double rmsPx = 0;     // stereoCalibrate's RMS reprojection error
  int viewsUsed = 0;
  PinholeCamera left, right;
  core::Mat3 R = core::Mat3::Identity();
  core::Vec3 T_mm = core::Vec3::Zero();
};

// pairs[i] = {left, right} corners of pair i (empty where not found); minViews pairs sharing at
// least 6 corners are needed.
StereoPairResult calibrateStereoPair(const BoardSpec& board,
                                     const std::vector<std::array<BoardCorners, 2>>& pairs,
                                     int width, int height, int minViews = 6);

}  // namespace nasion::calib
