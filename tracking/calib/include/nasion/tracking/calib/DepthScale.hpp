// The board's scale against a depth camera. A board whose square size in SPEC is wrong by a
// factor s gives board poses (and ref_T_sub's translation, the baseline) scaled by s: the corners
// are placed s times as far from the camera as they are. The Kinect's depth camera measures how
// far they are: the ratio measured / predicted depth at the corners is 1/s (1 with the right
// SPEC, up to the time-of-flight error, about 0.1-0.3 % of the distance plus a few mm).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "nasion/tracking/calib/Board.hpp"
#include "nasion/tracking/calib/Detect.hpp"
#include "nasion/tracking/core/CameraModel.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::calib {

// A depth image: z along the depth camera's axis, mm, 0 invalid; row-major, width x height of K.
struct DepthView {
  const std::uint16_t* mm = nullptr;
  core::Intrinsics K;
  core::Se3 depth_T_color;  // the device's factory extrinsic
};

// The median over the corners of depth measured / depth predicted from the board's pose in
// the color camera (PnP on the corners with SPEC's sizes); false with fewer than minPoints
// corners that have a valid depth pixel.
bool boardDepthRatio(const BoardSpec& board, const BoardCorners& corners,
                     const core::Intrinsics& color, const DepthView& depth, double& ratio,
                     int minPoints = 6);

// The verdict over the views' ratios (their median): SPEC's square size agrees, or is off by
// more than warnFraction (a warning) or refuseFraction (a refusal); the message says what the
// depth cameras measure the squares as and what to do.
struct ScaleVerdict {
  double ratio = 1.0;  // median measured / predicted
  int views = 0;
  double measuredSquareMm = 0;  // SPEC's square size times the ratio
  bool warn = false, refuse = false;
  std::string message;
};
ScaleVerdict judgeBoardScale(const BoardSpec& board, std::span<const double> ratios,
                             double warnFraction = 0.015, double refuseFraction = 0.03,
                             int minViews = 5);

}  // namespace nasion::calib
