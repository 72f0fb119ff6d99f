#include "nasion/tracking/filter/Filter.hpp"

#include <Eigen/Dense>

namespace nasion::filter {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kInitialSpeedMm = 500.0;  // 1-sigma of the unknown velocity at a (re)start
constexpr double kInitialSpeedDeg = 100.0;
}  // namespace

core::Se3 PoseFilter::update(std::int64_t tUs, const core::Se3& measured,
                             const core::Mat6& covariance,
                             core::Mat6* filteredCovariance) noexcept {
  const double dt = static_cast<double>(tUs - m_tUs) * 1e-6;
  if (!m_have || dt <= 0 || dt > m_c.maxGapS || !covariance.allFinite()) {
    m_have = true;
    m_tUs = tUs;
    m_T = measured;
    m_v.setZero();
    m_P.setZero();
    m_P.topLeftCorner<6, 6>() = covariance;
    for (int i = 0; i < 3; ++i) {
      m_P(6 + i, 6 + i) = kInitialSpeedMm * kInitialSpeedMm;
      m_P(9 + i, 9 + i) = (kInitialSpeedDeg * kDeg) * (kInitialSpeedDeg * kDeg);
    }
    if (filteredCovariance) *filteredCovariance = covariance;
    return measured;
  }
  // Predict: constant velocity, white-noise acceleration.
  m_T = core::Se3::exp(m_v * dt) * m_T;
  Mat12 F = Mat12::Identity();
  F.topRightCorner<6, 6>() = dt * core::Mat6::Identity();
  core::Vec6 q;
  const double qa = m_c.accelMmPerS2 * m_c.accelMmPerS2;
  const double qr = (m_c.accelDegPerS2 * kDeg) * (m_c.accelDegPerS2 * kDeg);
  q << qa, qa, qa, qr, qr, qr;
  const core::Mat6 Qd = q.asDiagonal();
  Mat12 Q;
  Q << Qd * (dt * dt * dt / 3.0), Qd * (dt * dt / 2.0), Qd * (dt * dt / 2.0), Qd * dt;
  m_P = F * m_P * F.transpose() + Q;
  // Update with the measured pose (its left-perturbation residual).
  const core::Vec6 y = (measured * m_T.inverse()).log();
  const core::Mat6 S = m_P.topLeftCorner<6, 6>() + covariance;
  const Eigen::LDLT<core::Mat6> ldlt(S);
  if (ldlt.info() != Eigen::Success) {
    m_have = false;
    return update(tUs, measured, covariance, filteredCovariance);
  }
  const Eigen::Matrix<double, 12, 6> K = ldlt.solve(m_P.topRows<6>()).transpose();
  const Eigen::Matrix<double, 12, 1> dx = K * y;
  m_T = core::Se3::exp(dx.head<6>()) * m_T;
  m_v += dx.tail<6>();
  m_P -= K * m_P.topRows<6>();
  m_P = 0.5 * (m_P + m_P.transpose()).eval();
  m_tUs = tUs;
  if (filteredCovariance) *filteredCovariance = m_P.topLeftCorner<6, 6>();
  return m_T;
}

}  // namespace nasion::filter
