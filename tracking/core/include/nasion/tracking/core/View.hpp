// A calibrated camera of the rig as the estimators see it: its intrinsics (pixels of one mode)
// and its pose in S_ref. The stereo, depth and fusion units all work on these.
#pragma once

#include "nasion/tracking/core/CameraModel.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

struct View {
  Intrinsics K;
  Se3 cam_T_ref;
};

}  // namespace nasion::core
