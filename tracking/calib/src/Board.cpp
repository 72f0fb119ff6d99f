#include "nasion/tracking/calib/Board.hpp"

#include <charconv>
#include <cmath>
#include <opencv2/aruco/charuco.hpp>

#include "Aruco.hpp"

namespace nasion::calib {

namespace {

std::vector<std::string_view> splitColon(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t p = s.find(':', start);
    out.push_back(s.substr(start, p == std::string_view::npos ? p : p - start));
    if (p == std::string_view::npos) return out;
    start = p + 1;
  }
}

bool parseInt(std::string_view s, int& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parseDouble(std::string_view s, double& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

constexpr std::pair<const char*, int> kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},   {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250}, {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},   {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250}, {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},   {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250}, {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},   {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250}, {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000}};

// Markers a dictionary holds (the number after the last '_').
int dictionarySize(std::string_view name) {
  int n = 0;
  parseInt(name.substr(name.rfind('_') + 1), n);
  return n;
}

}  // namespace

int dictionaryId(std::string_view name) noexcept {
  for (const auto& [n, id] : kDictionaries) {
    if (name == n) return id;
  }
  return -1;
}

core::Expected<BoardSpec> parseBoardSpec(std::string_view spec) {
  const auto bad = [&](const std::string& why) {
    return core::makeError("board '" + std::string(spec) + "': " + why +
                           " (expected chessboard:COLSxROWS:SQUARE_MM or "
                           "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT])");
  };
  const auto parts = splitColon(spec);
  BoardSpec b;
  if (parts[0] == "chessboard") {
    b.kind = BoardKind::Chessboard;
    if (parts.size() != 3) return bad("a chessboard has 3 fields");
  } else if (parts[0] == "charuco") {
    b.kind = BoardKind::Charuco;
    if (parts.size() != 4 && parts.size() != 5) return bad("a charuco board has 4 or 5 fields");
  } else {
    return bad("unknown kind '" + std::string(parts[0]) + "'");
  }
  const std::string_view dims = parts[1];
  const std::size_t x = dims.find('x');
  if (x == std::string_view::npos || !parseInt(dims.substr(0, x), b.cols) ||
      !parseInt(dims.substr(x + 1), b.rows))
    return bad("COLSxROWS: expected two integers, e.g. 8x6");
  const int minDim = b.kind == BoardKind::Charuco ? 3 : 2;
  if (b.cols < minDim || b.rows < minDim || b.cols > 64 || b.rows > 64)
    return bad("COLSxROWS: expected " + std::to_string(minDim) + "..64 each");
  if (!parseDouble(parts[2], b.squareMm) || !(b.squareMm >= 1 && b.squareMm <= 1000))
    return bad("SQUARE_MM: expected 1..1000 mm");
  if (b.kind == BoardKind::Charuco) {
    if (!parseDouble(parts[3], b.markerMm) || !(b.markerMm > 0 && b.markerMm < b.squareMm))
      return bad("MARKER_MM: expected 0 < MARKER_MM < SQUARE_MM");
    if (parts.size() == 5) b.dictionary = std::string(parts[4]);
    if (dictionaryId(b.dictionary) < 0)
      return bad("unknown dictionary '" + b.dictionary + "' (DICT_4X4_50 .. DICT_7X7_1000)");
    const int markers = b.cols * b.rows / 2;
    if (markers > dictionarySize(b.dictionary))
      return bad("the board needs " + std::to_string(markers) + " markers; " + b.dictionary +
                 " has " + std::to_string(dictionarySize(b.dictionary)));
  }
  return b;
}

std::string toString(const BoardSpec& b) {
  const auto num = [](double v) {
    char s[32];
    std::snprintf(s, sizeof s, "%g", v);
    return std::string(s);
  };
  std::string s = b.kind == BoardKind::Charuco ? "charuco:" : "chessboard:";
  s += std::to_string(b.cols) + "x" + std::to_string(b.rows) + ":" + num(b.squareMm);
  if (b.kind == BoardKind::Charuco) s += ":" + num(b.markerMm) + ":" + b.dictionary;
  return s;
}

BoardPattern::BoardPattern(const BoardSpec& b) : m_board(b) {
  const int squares = (b.innerCols() + 1) * (b.innerRows() + 1);
  m_markerOfSquare.assign(static_cast<std::size_t>(squares), -1);
  if (b.kind != BoardKind::Charuco) return;
  const auto board = makeCharucoBoard(b);
  m_cells = board->dictionary->markerSize + 2;
  const std::size_t cellCount = static_cast<std::size_t>(m_cells) * m_cells;
  m_bits.assign(board->ids.size() * cellCount, 0);
  for (std::size_t m = 0; m < board->ids.size(); ++m) {
    // The marker's top-left corner lies in its square; which square it is says where it goes.
    const cv::Point3f tl = board->objPoints[m][0];
    const int sx = static_cast<int>(tl.x / b.squareMm), sy = static_cast<int>(tl.y / b.squareMm);
    const int square = sy * (b.innerCols() + 1) + sx;
    m_markerOfSquare[static_cast<std::size_t>(square)] = static_cast<int>(m);
    cv::Mat bits;
    board->dictionary->drawMarker(board->ids[m], m_cells, bits, 1);
    for (int y = 0; y < m_cells; ++y)
      for (int x = 0; x < m_cells; ++x)
        m_bits[m * cellCount + static_cast<std::size_t>(y * m_cells + x)] =
            bits.at<std::uint8_t>(y, x) < 128 ? 1 : 0;
  }
}

bool BoardPattern::black(double xMm, double yMm) const noexcept {
  const BoardSpec& b = m_board;
  if (!(xMm >= 0 && yMm >= 0 && xMm < b.widthMm() && yMm < b.heightMm())) return false;
  const int sx = static_cast<int>(xMm / b.squareMm), sy = static_cast<int>(yMm / b.squareMm);
  if ((sx + sy) % 2 == 0) return true;
  const int square = sy * (b.innerCols() + 1) + sx;
  const int m = m_markerOfSquare[static_cast<std::size_t>(square)];
  if (m < 0) return false;
  const double inset = (b.squareMm - b.markerMm) / 2;
  const double mx = (xMm - sx * b.squareMm - inset) / b.markerMm;
  const double my = (yMm - sy * b.squareMm - inset) / b.markerMm;
  if (!(mx >= 0 && my >= 0 && mx < 1 && my < 1)) return false;
  const int cx = static_cast<int>(mx * m_cells), cy = static_cast<int>(my * m_cells);
  return m_bits[static_cast<std::size_t>(m) * static_cast<std::size_t>(m_cells * m_cells) +
                static_cast<std::size_t>(cy * m_cells + cx)] != 0;
}

BoardImage drawBoard(const BoardSpec& b, double pxPerMm) {
  BoardImage img;
  img.pxPerMm = pxPerMm;
  img.width = static_cast<int>(std::lround(b.widthMm() * pxPerMm));
  img.height = static_cast<int>(std::lround(b.heightMm() * pxPerMm));
  const BoardPattern pattern(b);
  img.gray.resize(static_cast<std::size_t>(img.width) * img.height);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x)
      img.gray[static_cast<std::size_t>(y) * img.width + x] =
          pattern.black((x + 0.5) / pxPerMm, (y + 0.5) / pxPerMm) ? 0 : 255;
  }
  return img;
}

}  // namespace nasion::calib
