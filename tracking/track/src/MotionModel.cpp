#include "nasion/tracking/track/MotionModel.hpp"

#include <algorithm>

namespace nasion::track {

bool MotionModel::predict(std::int64_t tUs, double maxAgeS, core::Se3& out) const noexcept {
  if (!m_hasLast) return false;
  const double dt = static_cast<double>(tUs - m_lastUs) * 1e-6;
  if (dt < 0 || dt > maxAgeS) return false;
  if (!m_hasPrev || m_lastUs == m_prevUs) {
    out = m_last;
    return true;
  }
  // Constant velocity in the tangent space (left): T(t) = Exp(v dt) T_last, with the smoothed
  // velocity, extrapolated at most kMaxExtrapolationS.
  out = core::Se3::exp(m_velocity * std::min(dt, kMaxExtrapolationS)) * m_last;
  return true;
}

void MotionModel::remember(std::int64_t tUs, const core::Se3& T) noexcept {
  if (m_hasLast && tUs > m_lastUs) {
    const core::Vec6 v =
        (T * m_last.inverse()).log() / (static_cast<double>(tUs - m_lastUs) * 1e-6);
    // Smoothed over about three frames: single-frame pose noise must not become a velocity.
    m_velocity = m_hasPrev ? core::Vec6(0.6 * m_velocity + 0.4 * v) : v;
  }
  if (m_hasLast) {
    m_prev = m_last;
    m_prevUs = m_lastUs;
    m_hasPrev = true;
  }
  m_last = T;
  m_lastUs = tUs;
  m_hasLast = true;
}

void MotionModel::reset() noexcept {
  m_hasLast = m_hasPrev = false;
  m_velocity.setZero();
}

void MotionModel::setSeed(std::int64_t tUs, const core::Se3& ref_T_head) noexcept {
  m_seed = ref_T_head;
  m_seedUs = tUs;
  m_hasSeed = true;
}

bool MotionModel::seedAt(std::int64_t tUs, double maxAgeS, core::Se3& out) const noexcept {
  if (!m_hasSeed) return false;
  const double dt = static_cast<double>(tUs - m_seedUs) * 1e-6;
  if (dt < 0 || dt > maxAgeS) return false;
  out = m_seed;
  return true;
}

}  // namespace nasion::track
