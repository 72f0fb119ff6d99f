#include "nasion/tracking/track/RigCheck.hpp"

#include <algorithm>

namespace nasion::track {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}  // namespace

void RigMonitor::add(std::int64_t tUs, const Se3& delta) noexcept {
  if (m_count == kCapacity) {
    m_first = (m_first + 1) % kCapacity;
    --m_count;
  }
  m_samples[(m_first + m_count) % kCapacity] = {tUs, delta};
  ++m_count;
}

Se3 RigMonitor::medianDisagreement(const Vec3& centreMm) const noexcept {
  if (m_count == 0) return Se3();
  // Each sample as [displacement of the centre (mm); rotation vector (rad)].
  std::array<core::Vec6, kCapacity> about{};
  for (std::size_t i = 0; i < m_count; ++i) {
    const Se3& d = m_samples[(m_first + i) % kCapacity].delta;
    about[i] << d * centreMm - centreMm, core::logSo3(d.rotation());
  }
  core::Vec6 med;
  std::array<double, kCapacity> v{};
  for (int k = 0; k < 6; ++k) {
    for (std::size_t i = 0; i < m_count; ++i) v[i] = about[i](k);
    const auto mid = v.begin() + static_cast<std::ptrdiff_t>(m_count / 2);
    std::nth_element(v.begin(), mid, v.begin() + static_cast<std::ptrdiff_t>(m_count));
    med(k) = *mid;
  }
  // The rotation about the centre, then its displacement: x -> R (x - c) + c + d.
  const core::Quat q = core::expSo3(med.tail<3>());
  return Se3(q, centreMm + med.head<3>() - q * centreMm);
}

const RigConsistency& RigMonitor::update(std::int64_t tUs, const Vec3& headMm) noexcept {
  const auto windowUs = static_cast<std::int64_t>(m_config.windowS * 1e6);
  while (m_count > 0 && m_samples[m_first].tUs < tUs - windowUs) {
    m_first = (m_first + 1) % kCapacity;
    --m_count;
  }
  m_state.samples = static_cast<int>(m_count);
  if (m_state.samples < m_config.minSamples) return m_state;  // the last decision stands
  Se3 delta = medianDisagreement(headMm);
  if (m_config.sinceStart) {
    if (!m_state.referenced) {
      // The reference: the first window that spans (nearly) windowS of samples.
      if (m_samples[m_first].tUs > tUs - windowUs * 9 / 10) return m_state;
      m_reference = delta;
      m_state.referenced = true;
    }
    delta = delta * m_reference.inverse();
  }
  m_state.displacementMm = (delta * headMm - headMm).norm();
  m_state.rotationDeg = core::logSo3(delta.rotation()).norm() / kDeg;
  const bool over = m_state.displacementMm > m_config.maxDisplacementMm ||
                    m_state.rotationDeg > m_config.maxRotationDeg;
  const bool clear = m_state.displacementMm < m_config.clearFraction * m_config.maxDisplacementMm &&
                     m_state.rotationDeg < m_config.clearFraction * m_config.maxRotationDeg;
  if (over) m_state.suspect = true;
  if (clear) m_state.suspect = false;
  return m_state;
}

void RigMonitor::reset() noexcept {
  m_first = m_count = 0;
  m_state = {};
  m_reference = Se3();
}

}  // namespace nasion::track
