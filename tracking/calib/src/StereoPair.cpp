#include "nasion/tracking/calib/StereoPair.hpp"

#include <opencv2/calib3d.hpp>

namespace nasion::calib {

namespace {

PinholeCamera toPinhole(const cv::Mat& K, const cv::Mat& d) {
  PinholeCamera c;
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) c.dist[static_cast<std::size_t>(i)] = d.at<double>(i);
  return c;
}

}  // namespace

StereoPairResult calibrateStereoPair(const BoardSpec& board,
                                     const std::vector<std::array<BoardCorners, 2>>& pairs,
                                     int width, int height, int minViews) {
  StereoPairResult res;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img[2];
  for (const auto& pr : pairs) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> l, r;
    for (std::size_t i = 0; i < pr[0].size(); ++i) {
      for (std::size_t j = 0; j < pr[1].size(); ++j) {
        if (pr[1].ids[j] != pr[0].ids[i]) continue;
        const core::Vec3 X = board.corner(pr[0].ids[i]);
        o.emplace_back(static_cast<float>(X.x()), static_cast<float>(X.y()), 0.0f);
        l.emplace_back(static_cast<float>(pr[0].px[i].x()), static_cast<float>(pr[0].px[i].y()));
        r.emplace_back(static_cast<float>(pr[1].px[j].x()), static_cast<float>(pr[1].px[j].y()));
      }
    }
    if (o.size() < 6) continue;
    obj.push_back(std::move(o));
    img[0].push_back(std::move(l));
    img[1].push_back(std::move(r));
  }
  res.viewsUsed = static_cast<int>(obj.size());
  if (res.viewsUsed < minViews) {
    res.message = std::to_string(res.viewsUsed) +
                  " image pairs with the board in both images (need " + std::to_string(minViews) +
                  "): take more pairs, with the board at several distances and tilts";
    return res;
  }
  const cv::Size size(width, height);
  cv::Mat K[2], D[2];
  for (int c = 0; c < 2; ++c) {
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(obj, img[c], size, K[c], D[c], rv, tv);
  }
  cv::Mat R, T, E, F;
  res.rmsPx = cv::stereoCalibrate(
      obj, img[0], img[1], K[0], D[0], K[1], D[1], size, R, T, E, F, cv::CALIB_USE_INTRINSIC_GUESS,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-9));
  res.left = toPinhole(K[0], D[0]);
  res.right = toPinhole(K[1], D[1]);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) res.R(i, j) = R.at<double>(i, j);
    res.T_mm(i) = T.at<double>(i);
  }
  res.ok = std::isfinite(res.rmsPx);
  if (!res.ok) res.message = "the stereo solve failed";
  return res;
}

}  // namespace nasion::calib
