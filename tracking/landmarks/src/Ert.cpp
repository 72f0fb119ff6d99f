#include "Ert.hpp"

#include <algorithm>
#include <cmath>

namespace nasion::landmarks::detail {

ErtFitter::ErtFitter(const ErtModel& model)
    : m_model(model), m_shape(model.initialShape.size()), m_features(model.maxFeatures) {}

float contrastGain(const GrayView& image, double left, double top, double right,
                   double bottom) noexcept {
  constexpr int kGrid = 16;
  const double w = right - left, h = bottom - top;
  double s = 0, s2 = 0;
  int n = 0;
  for (int j = 0; j < kGrid; ++j) {
    for (int i = 0; i < kGrid; ++i) {
      const auto x = static_cast<long>(left + w * (0.15 + 0.7 * (i + 0.5) / kGrid));
      const auto y = static_cast<long>(top + h * (0.15 + 0.7 * (j + 0.5) / kGrid));
      if (x < 0 || y < 0 || x >= image.width || y >= image.height) continue;
      const double p = image.data[y * static_cast<long>(image.stride) + x];
      s += p;
      s2 += p * p;
      ++n;
    }
  }
  if (n < kGrid * kGrid / 4) return 1.0f;
  const double mean = s / n;
  const double sd = std::sqrt(std::max(0.0, s2 / n - mean * mean));
  return static_cast<float>(
      std::clamp(kReferenceStd / std::max(sd, 1.0), 1.0, static_cast<double>(kMaxGain)));
}

void ErtFitter::fit(const GrayView& image, double left, double top, double right, double bottom,
                    float rollDeg, std::array<Point, kPointCount>& out, float gain) noexcept {
  const ErtModel& m = m_model;
  const std::size_t n = m.parts;
  std::copy(m.initialShape.begin(), m.initialShape.end(), m_shape.begin());
  // Unit box -> image: dlib's unnormalizing_tform (tl, tr, br corners), optionally rotated about
  // the box centre.
  const double w = right - left, h = bottom - top;
  const double cx = 0.5 * (left + right), cy = 0.5 * (top + bottom);
  const double a = static_cast<double>(rollDeg) * 3.14159265358979323846 / 180.0;
  const double ca = std::cos(a), sa = std::sin(a);
  const auto toImage = [&](double u, double v, double& x, double& y) {
    if (rollDeg == 0.0f) {
      x = left + u * w;
      y = top + v * h;
    } else {
      const double dx = (u - 0.5) * w, dy = (v - 0.5) * h;
      x = cx + ca * dx - sa * dy;
      y = cy + sa * dx + ca * dy;
    }
  };
  const float* ref = m.initialShape.data();
  for (const ErtModel::Level& level : m.levels) {
    // Similarity transform mean shape -> current shape (Umeyama; in 2-D, closed form), linear
    // part only, as dlib's find_tform_between_shapes(...).get_m().
    double mfx = 0, mfy = 0, mtx = 0, mty = 0;
    for (std::size_t i = 0; i < n; ++i) {
      mfx += ref[2 * i];
      mfy += ref[2 * i + 1];
      mtx += m_shape[2 * i];
      mty += m_shape[2 * i + 1];
    }
    mfx /= static_cast<double>(n);
    mfy /= static_cast<double>(n);
    mtx /= static_cast<double>(n);
    mty /= static_cast<double>(n);
    double sa2 = 0, sb = 0, sf = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double fx = ref[2 * i] - mfx, fy = ref[2 * i + 1] - mfy;
      const double tx = m_shape[2 * i] - mtx, ty = m_shape[2 * i + 1] - mty;
      sa2 += fx * tx + fy * ty;
      sb += fx * ty - fy * tx;
      sf += fx * fx + fy * fy;
    }
    const float t00 = static_cast<float>(sa2 / sf), t01 = static_cast<float>(-sb / sf);
    const float t10 = static_cast<float>(sb / sf), t11 = static_cast<float>(sa2 / sf);
    const std::size_t features = level.anchor.size();
    for (std::size_t i = 0; i < features; ++i) {
      const float dx = level.delta[2 * i], dy = level.delta[2 * i + 1];
      const std::size_t k = level.anchor[i];
      const float u = t00 * dx + t01 * dy + m_shape[2 * k];
      const float v = t10 * dx + t11 * dy + m_shape[2 * k + 1];
      double x = 0, y = 0;
      toImage(u, v, x, y);
      const long px = static_cast<long>(std::floor(x + 0.5)),
                 py = static_cast<long>(std::floor(y + 0.5));
      m_features[i] =
          (px >= 0 && py >= 0 && px < image.width && py < image.height)
              ? gain * static_cast<float>(image.data[py * static_cast<long>(image.stride) + px])
              : 0.0f;
    }
    for (const ErtModel::Tree& t : level.trees) {
      std::uint32_t i = 0;
      while (i < t.splitCount) {
        const ErtModel::Split& s = level.splits[t.firstSplit + i];
        i = (m_features[s.idx1] - m_features[s.idx2] > s.thresh) ? 2 * i + 1 : 2 * i + 2;
      }
      const float* leaf =
          &level.leaves[(static_cast<std::size_t>(t.firstLeaf) + (i - t.splitCount)) * 2 * n];
      for (std::size_t j = 0; j < 2 * n; ++j) m_shape[j] += leaf[j];
    }
  }
  for (std::size_t i = 0; i < std::min<std::size_t>(n, kPointCount); ++i) {
    double x = 0, y = 0;
    toImage(m_shape[2 * i], m_shape[2 * i + 1], x, y);
    out[i] = {static_cast<float>(x), static_cast<float>(y)};
  }
}

}  // namespace nasion::landmarks::detail
