#include "nasion/hal/clock/ClockMapper.hpp"

#include <algorithm>
#include <cmath>

namespace nasion::hal {

ClockMapper::ClockMapper(std::size_t window, std::size_t minSamples)
    : m_window(std::max<std::size_t>(window, 4)),
      m_min(std::clamp<std::size_t>(minSamples, 3, m_window)),
      m_device(new std::int64_t[m_window]),
      m_host(new std::int64_t[m_window]),
      m_scratch(new double[m_window]),
      m_inlier(new std::uint8_t[m_window]) {}

void ClockMapper::reset() noexcept {
  m_head = m_count = 0;
  m_fit = {};
  m_a = 0.0;
  m_b = 1000.0;
}

void ClockMapper::add(std::int64_t deviceUs, std::int64_t hostNs) noexcept {
  if (m_fit.samples == 0) {
    m_refDevice = deviceUs;
    m_refHost = hostNs;
  }
  const std::size_t slot = (m_head + m_count) % m_window;
  m_device[slot] = deviceUs;
  m_host[slot] = hostNs;
  if (m_count < m_window) {
    ++m_count;
  } else {
    m_head = (m_head + 1) % m_window;
  }
  ++m_fit.samples;
  refit();
  if (m_fit.valid && static_cast<double>(hostNs - toHostNs(deviceUs)) > 5e6) ++m_fit.outliers;
}

void ClockMapper::refit() noexcept {
  if (m_count < m_min) return;
  auto x = [&](std::size_t i) {
    return static_cast<double>(m_device[(m_head + i) % m_window] - m_refDevice);
  };
  auto y = [&](std::size_t i) {
    return static_cast<double>(m_host[(m_head + i) % m_window] - m_refHost);
  };
  auto leastSquares = [&](bool inliersOnly, double& a, double& b) {
    double n = 0, sx = 0, sy = 0;
    for (std::size_t i = 0; i < m_count; ++i) {
      if (inliersOnly && !m_inlier[i]) continue;
      n += 1, sx += x(i), sy += y(i);
    }
    if (n < 2) return false;
    const double mx = sx / n, my = sy / n;
    double sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < m_count; ++i) {
      if (inliersOnly && !m_inlier[i]) continue;
      sxx += (x(i) - mx) * (x(i) - mx);
      sxy += (x(i) - mx) * (y(i) - my);
    }
    if (sxx <= 0) return false;
    b = sxy / sxx;
    a = my - b * mx;
    return true;
  };
  double a = m_a, b = m_b;
  if (!leastSquares(false, a, b)) return;
  // Keep the lowest 30 % of residuals and refit on them, until the line settles on the envelope.
  for (int pass = 0; pass < 6; ++pass) {
    for (std::size_t i = 0; i < m_count; ++i) m_scratch[i] = y(i) - (a + b * x(i));
    double* s = m_scratch.get();
    const std::size_t k = std::max<std::size_t>(2, m_count * 3 / 10);
    std::nth_element(s, s + k, s + m_count);
    const double cut = s[k];
    for (std::size_t i = 0; i < m_count; ++i) m_inlier[i] = (y(i) - (a + b * x(i))) <= cut ? 1 : 0;
    double a2 = a, b2 = b;
    if (!leastSquares(true, a2, b2)) break;
    a = a2, b = b2;
  }
  // Shift to the 5th percentile of the inlier residuals: the envelope of the fastest arrivals.
  std::size_t n = 0;
  double mean = 0;
  for (std::size_t i = 0; i < m_count; ++i) {
    if (!m_inlier[i]) continue;
    m_scratch[n] = y(i) - (a + b * x(i));
    mean += m_scratch[n++];
  }
  mean /= static_cast<double>(n);
  double var = 0;
  for (std::size_t i = 0; i < n; ++i) var += (m_scratch[i] - mean) * (m_scratch[i] - mean);
  std::nth_element(m_scratch.get(), m_scratch.get() + n / 20, m_scratch.get() + n);
  a += m_scratch[n / 20];
  m_a = a;
  m_b = b;
  m_fit.valid = true;
  m_fit.driftPpm = (b / 1000.0 - 1.0) * 1e6;
  m_fit.jitterUs = std::sqrt(var / static_cast<double>(n)) / 1000.0;
}

std::int64_t ClockMapper::toHostNs(std::int64_t deviceUs) const noexcept {
  return m_refHost + static_cast<std::int64_t>(
                         std::llround(m_a + m_b * static_cast<double>(deviceUs - m_refDevice)));
}

std::int64_t ClockMapper::toDeviceUs(std::int64_t hostNs) const noexcept {
  return m_refDevice + static_cast<std::int64_t>(
                           std::llround((static_cast<double>(hostNs - m_refHost) - m_a) / m_b));
}

}  // namespace nasion::hal
