#include "nasion/tracking/track/FaceRegions.hpp"

#include <algorithm>
#include <cmath>

namespace nasion::track {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Bounding box of the projected inner-face landmarks (17..67) and the eye-line roll.
bool projectedFace(const View& v, const Se3& T, const std::array<Vec3, 68>& lm, double& cx,
                   double& cy, double& size, double& rollDeg) noexcept {
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  Vec2 e36 = Vec2::Zero(), e45 = Vec2::Zero();
  for (std::size_t i = 17; i < 68; ++i) {
    Vec2 uv;
    if (!core::project(v.K, v.cam_T_ref * (T * lm[i]), uv)) return false;
    x0 = std::min(x0, uv.x());
    y0 = std::min(y0, uv.y());
    x1 = std::max(x1, uv.x());
    y1 = std::max(y1, uv.y());
    if (i == 36) e36 = uv;
    if (i == 45) e45 = uv;
  }
  cx = 0.5 * (x0 + x1);
  cy = 0.5 * (y0 + y1);
  size = std::max(x1 - x0, y1 - y0);
  rollDeg = std::atan2(e45.y() - e36.y(), e45.x() - e36.x()) * 180.0 / kPi;
  return size > 8;
}
}  // namespace

bool FaceRegions::regionAround(const View& view, const Se3& ref_T_head, Roi& out) const noexcept {
  double cx = 0, cy = 0, size = 0, roll = 0;
  if (!projectedFace(view, ref_T_head, m_landmarks, cx, cy, size, roll)) return false;
  const core::Intrinsics& K = view.K;
  const double half = 0.5 * size * std::max(1.0, m_boxScale) * 1.9;
  out.x = std::clamp(static_cast<int>(cx - half), 0, K.width - 1);
  out.y = std::clamp(static_cast<int>(cy - half), 0, K.height - 1);
  out.width = std::clamp(static_cast<int>(2 * half), 16, K.width - out.x);
  out.height = std::clamp(static_cast<int>(2 * half), 16, K.height - out.y);
  out.scale = 1;
  return true;
}

bool FaceRegions::fit(landmarks::Detector& detector, const View& view, const CameraInput& in,
                      const Se3* around, std::array<landmarks::Point, 68>& out) noexcept {
  if (!in.color || in.gray.data == nullptr) return false;
  const double s = in.scale;
  double cx = 0, cy = 0, size = 0, roll = 0;
  if (around != nullptr && projectedFace(view, *around, m_landmarks, cx, cy, size, roll)) {
    const double bs = size * m_boxScale;
    const landmarks::Box box{static_cast<float>((cx + m_boxDx * size - 0.5 * bs - in.offsetX) / s),
                             static_cast<float>((cy + m_boxDy * size - 0.5 * bs - in.offsetY) / s),
                             static_cast<float>(bs / s), static_cast<float>(bs / s)};
    const landmarks::Face f = detector.fit(in.gray, box, static_cast<float>(roll));
    for (std::size_t i = 0; i < 68; ++i)
      out[i] = {static_cast<float>(f.points[i].x * s + in.offsetX),
                static_cast<float>(f.points[i].y * s + in.offsetY)};
    return true;
  }
  // Acquire: face detection (allocates; only here).
  const auto faces = detector.detect(in.gray, 0, 0.3, 40.0f);
  if (faces.empty()) return false;
  const landmarks::Face& f = faces[0];
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  for (std::size_t i = 0; i < 68; ++i) {
    out[i] = {static_cast<float>(f.points[i].x * s + in.offsetX),
              static_cast<float>(f.points[i].y * s + in.offsetY)};
    if (i < 17) continue;
    x0 = std::min(x0, static_cast<double>(out[i].x));
    y0 = std::min(y0, static_cast<double>(out[i].y));
    x1 = std::max(x1, static_cast<double>(out[i].x));
    y1 = std::max(y1, static_cast<double>(out[i].y));
  }
  // How the HOG detector's box relates to the landmarks: reused to place boxes while tracking
  // (the shape predictor was trained on HOG boxes; a BlazeFace acquisition keeps the defaults).
  const double lmSize = std::max(x1 - x0, y1 - y0);
  if (lmSize > 8 && std::abs(f.rollDeg) < 1e-3f && !f.fromBlazeFace) {
    const double bw = f.box.width * s;
    m_boxScale = bw / lmSize;
    m_boxDx = (f.box.x * s + in.offsetX + 0.5 * bw - 0.5 * (x0 + x1)) / lmSize;
    m_boxDy = (f.box.y * s + in.offsetY + 0.5 * f.box.height * s - 0.5 * (y0 + y1)) / lmSize;
  }
  return true;
}

}  // namespace nasion::track
