// What the tracker is given per color camera and frame, and what it asks to be decoded next.
#pragma once

#include <array>
#include <cstdint>

#include "nasion/tracking/core/View.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"

namespace nasion::track {

using core::Se3;
using core::Vec2;
using core::Vec3;
using core::View;

struct CameraInput {
  bool color = false;                    // a decoded color region is given
  landmarks::GrayView gray;              // the decoded region
  int offsetX = 0, offsetY = 0;          // its top-left corner in full-resolution pixels
  int scale = 1;                         // 2: decoded at half resolution (acquisition)
  const std::uint16_t* depth = nullptr;  // depth image (depth camera's size), nullptr if none
};

// Landmarks fitted by the caller, full-resolution pixels, per color camera.
struct FittedLandmarks {
  bool have[2] = {false, false};
  std::array<landmarks::Point, 68> points[2]{};
};

// The part of a color image the tracker wants decoded for the next frame.
struct Roi {
  int x = 0, y = 0, width = 0, height = 0;  // full-resolution pixels
  int scale = 1;                            // 2: the whole frame at half resolution
  bool wanted = true;
};

}  // namespace nasion::track
