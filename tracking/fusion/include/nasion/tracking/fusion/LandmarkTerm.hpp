// The fused solve's landmark term: reprojection residuals of the model's landmarks in both color
// cameras (stereo/Reprojection.hpp), Huber-weighted, added to the normal equations. Pure,
// allocation-free.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>

#include "nasion/tracking/core/GaussNewton.hpp"
#include "nasion/tracking/core/View.hpp"

namespace nasion::fusion {

using core::Se3;
using core::Vec2;
using core::Vec3;
using core::View;

inline constexpr std::size_t kModelLandmarks = 68;  // Multi-PIE, 0-based as dlib

// One landmark seen in one color camera.
struct LandmarkObservation {
  int camera = 0;          // 0 master, 1 subordinate
  std::uint8_t index = 0;  // which of the model's landmarks
  Vec2 uv = Vec2::Zero();  // full-resolution pixels
};

// What one pass of the term found.
struct LandmarkStats {
  int used = 0;              // observations that project
  double sumSquaresPx2 = 0;  // their squared reprojection errors (px^2), unweighted
  double rmsPx() const noexcept { return used > 0 ? std::sqrt(sumSquaresPx2 / used) : -1; }
};

class LandmarkTerm {
 public:
  // model: the landmarks the observations are of (S_head, mm). Each residual weighs
  // 1 / sigmaPx^2, Huber beyond huberPx (on the 2D error's length).
  LandmarkTerm(const View color[2], const std::array<Vec3, kModelLandmarks>& model, double sigmaPx,
               double huberPx)
      : m_color{color[0], color[1]}, m_model(model), m_sigmaPx(sigmaPx), m_huberPx(huberPx) {}

  // Adds the observations' residuals at ref_T_head to the pose rows of ne (2 residuals each);
  // observations that do not project are skipped.
  void accumulate(std::span<const LandmarkObservation> observations, const Se3& ref_T_head,
                  core::NormalEquations& ne, LandmarkStats& stats) const noexcept;

 private:
  View m_color[2];
  std::array<Vec3, kModelLandmarks> m_model;
  double m_sigmaPx, m_huberPx;
};

}  // namespace nasion::fusion
