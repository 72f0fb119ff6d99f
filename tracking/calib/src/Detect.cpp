#include "nasion/tracking/calib/Detect.hpp"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "Aruco.hpp"

namespace nasion::calib {

const char* toString(DetectStatus s) noexcept {
  switch (s) {
    case DetectStatus::Found:
      return "found";
    case DetectStatus::NotFound:
      return "not found";
    case DetectStatus::Mismatch:
      return "board does not match SPEC";
  }
  return "?";
}

namespace {

cv::Mat wrap(const GrayView& g) {
  // OpenCV only reads the image; the const_cast is its API's.
  return {g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.data),  // NOLINT
          static_cast<std::size_t>(g.strideBytes)};
}

// The mean grey level of the outer square beyond a grid corner: the square diagonally outwards
// from corner `at`, away from the inner corner `inner` (its centre is half the diagonal out).
double squareLevel(const cv::Mat& img, const cv::Point2f& at, const cv::Point2f& inner) {
  const cv::Point2f c = at + 0.5f * (at - inner);
  const float half = std::max(1.0f, 0.15f * static_cast<float>(cv::norm(at - inner)));
  const cv::Rect r(
      cv::Point(static_cast<int>(std::floor(c.x - half)), static_cast<int>(std::floor(c.y - half))),
      cv::Point(static_cast<int>(std::ceil(c.x + half)) + 1,
                static_cast<int>(std::ceil(c.y + half)) + 1));
  const cv::Rect inside = r & cv::Rect(0, 0, img.cols, img.rows);
  return inside.area() > 0 ? cv::mean(img(inside))[0] : -1.0;
}

// calib3d's detector, then cornerSubPix. The detector may return the grid from either end (a
// 180-degree rotation of the order). On a board whose inner-corner counts differ in parity (9x6)
// the two end squares differ in colour: corner 0 is put at the dark one, the same physical
// corner in every view and in both cameras, whatever the board's tilt. On a board whose counts
// are both even or both odd the pattern itself is symmetric: corner 0 is the one nearest the
// image's top-left, as on a board held printed side up (both cameras agree unless the board is
// turned about 45 degrees).
DetectResult detectChessboard(const BoardSpec& b, const cv::Mat& img) {
  DetectResult r;
  std::vector<cv::Point2f> pts;
  const cv::Size pattern(b.cols, b.rows);
  if (!cv::findChessboardCorners(
          img, pattern, pts,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK)) {
    r.detail =
        "no " + std::to_string(b.cols) + "x" + std::to_string(b.rows) + " inner-corner chessboard";
    return r;
  }
  cv::cornerSubPix(img, pts, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 40, 0.001));
  // Row-major with `cols` per row: corner 0 must be nearer the top-left than the last one, and
  // the first row must run to the right.
  const cv::Point2f first = pts.front(), last = pts.back();
  const std::size_t n = pts.size(), cols = static_cast<std::size_t>(b.cols);
  const double level0 = b.rows >= 2 && b.cols >= 2 ? squareLevel(img, first, pts[cols + 1]) : -1,
               levelN = b.rows >= 2 && b.cols >= 2 ? squareLevel(img, last, pts[n - cols - 2]) : -1;
  if ((b.cols + b.rows) % 2 == 1 && level0 >= 0 && levelN >= 0 &&
      std::abs(level0 - levelN) > 20.0) {
    if (level0 > levelN) std::reverse(pts.begin(), pts.end());
  } else if (first.x + first.y > last.x + last.y) {
    std::reverse(pts.begin(), pts.end());
  }
  r.status = DetectStatus::Found;
  r.corners.ids.resize(pts.size());
  r.corners.px.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    r.corners.ids[i] = static_cast<int>(i);
    r.corners.px[i] = core::Vec2(pts[i].x, pts[i].y);
  }
  return r;
}

// aruco's interpolated corners come from the markers' homographies and are not at the saddle
// point (in OpenCV 4.6 they are half a pixel off on a rendered board): each is refined by
// cornerSubPix in a window that stays inside the white gap between the corner and the markers
// beside it, from the distance to its nearest neighbour (about one square).
void refineCharucoCorners(const BoardSpec& b, const cv::Mat& img, std::vector<cv::Point2f>& pts) {
  const double gapFraction = (b.squareMm - b.markerMm) / (2.0 * b.squareMm);
  const cv::TermCriteria term(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 40, 0.001);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < pts.size(); ++j) {
      if (j != i) nearest = std::min(nearest, static_cast<double>(cv::norm(pts[i] - pts[j])));
    }
    if (!std::isfinite(nearest)) nearest = 20;
    const int half = std::clamp(static_cast<int>(nearest * gapFraction), 2, 6);
    std::vector<cv::Point2f> one{pts[i]};
    cv::cornerSubPix(img, one, cv::Size(half, half), cv::Size(-1, -1), term);
    // A corner that wandered off (no saddle in the window) keeps aruco's position.
    if (cv::norm(one[0] - pts[i]) < half) pts[i] = one[0];
  }
}

DetectResult detectCharuco(const BoardSpec& b, const cv::Mat& img, int minCorners) {
  DetectResult r;
  const auto board = makeCharucoBoard(b);
  std::vector<std::vector<cv::Point2f>> markerCorners, rejected;
  std::vector<int> markerIds;
  const auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;  // charuco refines its own
  cv::aruco::detectMarkers(img, board->dictionary, markerCorners, markerIds, params, rejected);
  r.markers = static_cast<int>(markerIds.size());
  const int boardMarkers = static_cast<int>(board->ids.size());
  int foreign = 0;
  for (int id : markerIds) foreign += id >= boardMarkers ? 1 : 0;
  if (foreign >= 2 && foreign * 2 >= r.markers) {
    r.status = DetectStatus::Mismatch;
    r.detail = std::to_string(foreign) + " of " + std::to_string(r.markers) + " " + b.dictionary +
               " markers have ids beyond the " + std::to_string(boardMarkers) + " of a " +
               std::to_string(b.cols) + "x" + std::to_string(b.rows) + " board";
    return r;
  }
  if (markerIds.empty()) {
    r.detail = "no " + b.dictionary + " markers";
    return r;
  }
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(markerCorners, markerIds, img, board, corners, ids,
                                       cv::noArray(), cv::noArray(), 2);
  if (static_cast<int>(ids.size()) < minCorners) {
    r.detail = std::to_string(ids.size()) + " ChArUco corners (fewer than " +
               std::to_string(minCorners) + ")";
    return r;
  }
  refineCharucoCorners(b, img, corners);
  r.status = DetectStatus::Found;
  r.corners.ids = ids;
  r.corners.px.resize(corners.size());
  for (std::size_t i = 0; i < corners.size(); ++i)
    r.corners.px[i] = core::Vec2(corners[i].x, corners[i].y);
  return r;
}

}  // namespace

DetectResult detectBoard(const BoardSpec& board, const GrayView& image, int minCorners) {
  const cv::Mat img = wrap(image);
  return board.kind == BoardKind::Chessboard ? detectChessboard(board, img)
                                             : detectCharuco(board, img, minCorners);
}

void agreeChessboardOrder(const BoardSpec& b, const BoardCorners& first, BoardCorners& second) {
  const auto n = static_cast<std::size_t>(b.cornerCount());
  if (b.kind != BoardKind::Chessboard || (b.cols + b.rows) % 2 == 1 || n < 2 || first.size() != n ||
      second.size() != n)
    return;
  if ((first.px.back() - first.px.front()).dot(second.px.back() - second.px.front()) >= 0) return;
  for (int& id : second.ids) id = static_cast<int>(n) - 1 - id;
}

}  // namespace nasion::calib
