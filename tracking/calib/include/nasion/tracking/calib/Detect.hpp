// Board detection in one 8-bit gray image: OpenCV calib3d's chessboard detector with sub-pixel
// refinement, or OpenCV aruco's markers and ChArUco corners (which tolerates a board partly out
// of view). Corners are in distorted pixel coordinates, (0, 0) the centre of the top-left pixel.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nasion/tracking/calib/Board.hpp"
#include "nasion/tracking/core/CameraModel.hpp"

namespace nasion::calib {

// The corners of one board seen by one camera: ids (Board.hpp) and pixel positions.
struct BoardCorners {
  std::vector<int> ids;
  std::vector<core::Vec2> px;
  std::size_t size() const noexcept { return ids.size(); }
};

enum class DetectStatus : std::uint8_t {
  Found,
  NotFound,  // no board, or too little of it
  Mismatch,  // a board is there but not the one SPEC describes (markers of other ids)
};
const char* toString(DetectStatus s) noexcept;

struct DetectResult {
  DetectStatus status = DetectStatus::NotFound;
  BoardCorners corners;
  int markers = 0;     // charuco: markers found
  std::string detail;  // why NotFound / Mismatch
};

struct GrayView {
  const std::uint8_t* data = nullptr;
  int width = 0, height = 0, strideBytes = 0;
};

// minCorners: fewer ChArUco corners than this is NotFound (a chessboard is all or nothing).
DetectResult detectBoard(const BoardSpec& board, const GrayView& image, int minCorners = 6);

// Two cameras' views of one chessboard whose pattern is the same after a half turn (inner-corner
// counts both even or both odd), each ordered by the image's top-left: near a 45-degree roll the
// two can disagree. When their grids run opposite ways (corner 0 to the last corner) the second
// view's ids are turned to agree with the first's (cameras side by side see the board at about
// the same roll). Any other board, or an incomplete view: unchanged.
void agreeChessboardOrder(const BoardSpec& board, const BoardCorners& first, BoardCorners& second);

}  // namespace nasion::calib
