#include "nasion/tracking/calib/DepthScale.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "nasion/tracking/calib/RigCalib.hpp"

namespace nasion::calib {

namespace {
double median(std::vector<double> v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}
}  // namespace

bool boardDepthRatio(const BoardSpec& board, const BoardCorners& corners,
                     const core::Intrinsics& color, const DepthView& depth, double& ratio,
                     int minPoints) {
  core::Se3 cam_T_board;
  if (depth.mm == nullptr || !estimateBoardPose(board, corners, color, cam_T_board)) return false;
  std::vector<double> r;
  r.reserve(corners.size());
  for (const int id : corners.ids) {
    const core::Vec3 p = depth.depth_T_color * (cam_T_board * board.corner(id));
    core::Vec2 uv;
    if (p.z() <= 0 || !core::project(depth.K, p, uv)) continue;
    const long u = std::lround(uv.x()), v = std::lround(uv.y());
    if (u < 0 || v < 0 || u >= depth.K.width || v >= depth.K.height) continue;
    const std::uint16_t d =
        depth.mm[static_cast<std::size_t>(v) * static_cast<std::size_t>(depth.K.width) +
                 static_cast<std::size_t>(u)];
    if (d != 0) r.push_back(d / p.z());
  }
  if (static_cast<int>(r.size()) < minPoints) return false;
  ratio = median(std::move(r));
  return true;
}

ScaleVerdict judgeBoardScale(const BoardSpec& board, std::span<const double> ratios,
                             double warnFraction, double refuseFraction, int minViews) {
  ScaleVerdict v;
  v.views = static_cast<int>(ratios.size());
  if (v.views < minViews) {
    v.message = "the board's scale was not checked: " + std::to_string(v.views) +
                " views with depth on the board (" + std::to_string(minViews) + " needed)";
    return v;
  }
  v.ratio = median(std::vector<double>(ratios.begin(), ratios.end()));
  v.measuredSquareMm = board.squareMm * v.ratio;
  const double off = std::abs(v.ratio - 1.0);
  v.refuse = off > refuseFraction;
  v.warn = !v.refuse && off > warnFraction;
  char text[400];
  std::snprintf(
      text, sizeof text,
      "the depth cameras measure the board %.1f %% %s than its SPEC says (median over "
      "%d views): its squares are about %.2f mm, SPEC says %.2f mm%s",
      off * 100, v.ratio > 1 ? "larger" : "smaller", v.views, v.measuredSquareMm, board.squareMm,
      v.refuse || v.warn ? ". A wrong square size scales the baseline: measure the printed squares "
                           "(and markers) and give that SPEC"
                         : "");
  v.message = text;
  return v;
}

}  // namespace nasion::calib
