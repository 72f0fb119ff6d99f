// The optional smoothing filter: a constant-velocity Kalman filter on SE(3) over the tracker's
// poses, weighted by their 6x6 covariance. It puts out the estimate at the measurement's own time
// (no buffering: it adds no delay of its own, a few microseconds of computation); for motion at
// constant velocity it is unbiased, and under acceleration it lags by an amount set by the
// process noise (measured by unit.filter, stated in tracking/filter/README.md). Invalid poses
// are not fed; a gap longer than maxGapS, or a re-acquisition, restarts it. Fixed size, no heap.
#pragma once

#include <cstdint>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::filter {

struct FilterConfig {
  bool enabled = false;
  // Density of the white-noise acceleration, per axis (mm/s^2/sqrt(Hz), deg/s^2/sqrt(Hz)): the
  // trade between smoothing and lag. At 100, with 0.5 mm pose noise: noise RMS -16 %, and at most
  // 0.2 mm of lag error under the protocol's 500 mm/s^2 sway (test unit.filter).
  double accelMmPerS2 = 100.0;
  double accelDegPerS2 = 50.0;
  double maxGapS = 0.2;  // longer without a valid pose: restart from the next measurement
};

class PoseFilter {
 public:
  explicit PoseFilter(const FilterConfig& c = {}) : m_c(c) {}
  // Feeds a valid pose (S_ref <- S_head, at tUs, with its covariance in the tracker's
  // convention: left perturbation, [translation mm; rotation rad]); returns the filtered pose
  // and writes its covariance.
  core::Se3 update(std::int64_t tUs, const core::Se3& measured, const core::Mat6& covariance,
                   core::Mat6* filteredCovariance = nullptr) noexcept;
  void reset() noexcept { m_have = false; }
  bool active() const noexcept { return m_have; }

 private:
  using Mat12 = Eigen::Matrix<double, 12, 12>;
  FilterConfig m_c;
  bool m_have = false;
  std::int64_t m_tUs = 0;
  core::Se3 m_T;
  core::Vec6 m_v = core::Vec6::Zero();  // S_ref tangent per second
  Mat12 m_P = Mat12::Identity();
};

}  // namespace nasion::filter
