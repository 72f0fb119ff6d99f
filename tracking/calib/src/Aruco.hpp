// OpenCV aruco objects of a board SPEC (private to tracking/calib).
#pragma once

#include <opencv2/aruco/charuco.hpp>

#include "nasion/tracking/calib/Board.hpp"

namespace nasion::calib {

inline cv::Ptr<cv::aruco::Dictionary> makeDictionary(const BoardSpec& b) {
  return cv::aruco::getPredefinedDictionary(dictionaryId(b.dictionary));
}

inline cv::Ptr<cv::aruco::CharucoBoard> makeCharucoBoard(const BoardSpec& b) {
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.squareMm),
                                         static_cast<float>(b.markerMm), makeDictionary(b));
}

}  // namespace nasion::calib
