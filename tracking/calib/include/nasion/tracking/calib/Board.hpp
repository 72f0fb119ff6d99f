// Calibration boards: the SPEC text of `nasion calibrate --board` and `nasion synth --board`, each
// corner's position on the board, and the board's printed image.
//
//   chessboard:COLSxROWS:SQUARE_MM                  inner corners (OpenCV calib3d's patternSize)
//   charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT]     squares (OpenCV aruco's CharucoBoard), DICT
//                                                    one of DICT_4X4_50 .. DICT_7X7_1000, default
//                                                    DICT_5X5_100
//
// Board frame (mm): origin at the board's top-left outer corner as printed, x to the right, y
// down, z = x cross y (into the board, away from a camera that sees it printed side up), as
// OpenCV's boards. Corner ids are row-major over the inner corners: id = row * cols + col, where
// (col, row) sits at ((col + 1) * square, (row + 1) * square). For a ChArUco board these are
// OpenCV's charuco ids; for a chessboard the detector orders its corners this way.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::calib {

enum class BoardKind : std::uint8_t { Chessboard, Charuco };

struct BoardSpec {
  BoardKind kind = BoardKind::Charuco;
  int cols = 8, rows = 6;  // charuco: squares; chessboard: inner corners
  double squareMm = 40.0;
  double markerMm = 30.0;                   // charuco only
  std::string dictionary = "DICT_5X5_100";  // charuco only

  int innerCols() const noexcept { return kind == BoardKind::Charuco ? cols - 1 : cols; }
  int innerRows() const noexcept { return kind == BoardKind::Charuco ? rows - 1 : rows; }
  int cornerCount() const noexcept { return innerCols() * innerRows(); }
  // The printed area (squares only), mm.
  double widthMm() const noexcept { return (innerCols() + 1) * squareMm; }
  double heightMm() const noexcept { return (innerRows() + 1) * squareMm; }
  // Corner `id` in the board frame (z = 0), mm.
  core::Vec3 corner(int id) const noexcept {
    const int col = id % innerCols(), row = id / innerCols();
    return {(col + 1) * squareMm, (row + 1) * squareMm, 0.0};
  }
};

inline constexpr const char* kDefaultBoard = "charuco:8x6:40:30";

// Parses SPEC; the error says what was expected.
core::Expected<BoardSpec> parseBoardSpec(std::string_view spec);
std::string toString(const BoardSpec& b);

// OpenCV's id of a dictionary name (cv::aruco::PREDEFINED_DICTIONARY_NAME), -1 if unknown.
int dictionaryId(std::string_view name) noexcept;

// The printed pattern as a function of the board frame: whether a point is black. Squares
// alternate from a black top-left square; a ChArUco board's white squares hold its markers
// (OpenCV's layout and bits, one border cell), centred in them.
class BoardPattern {
 public:
  explicit BoardPattern(const BoardSpec& b);
  // Outside [0, widthMm) x [0, heightMm): white (the plate's margin).
  bool black(double xMm, double yMm) const noexcept;

 private:
  BoardSpec m_board;
  int m_cells = 0;                    // marker cells across, border included
  std::vector<int> m_markerOfSquare;  // per square (row-major): marker index or -1
  std::vector<std::uint8_t> m_bits;   // per marker: m_cells x m_cells, 1 = black
};

// The board as printed, 8-bit gray (0 black, 255 white), pxPerMm pixels per mm, covering exactly
// [0, widthMm) x [0, heightMm) of the board frame: pixel (i, j) is the square
// [i / pxPerMm, (i + 1) / pxPerMm) x [j / pxPerMm, (j + 1) / pxPerMm). The top-left square is
// black.
struct BoardImage {
  int width = 0, height = 0;
  double pxPerMm = 0;
  std::vector<std::uint8_t> gray;  // row-major, stride = width
};
// Each pixel samples the pattern at its centre.
BoardImage drawBoard(const BoardSpec& b, double pxPerMm);

}  // namespace nasion::calib
