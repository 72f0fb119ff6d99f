#include <algorithm>
#include <cmath>

#include "nasion/sim/sensor/Noise.hpp"
#include "nasion/sim/sensor/Sensor.hpp"

namespace nasion::sim {

void exposeStatic(std::span<const float> radiance, const SensorOptions& s, std::uint64_t seed,
                  std::vector<std::uint8_t>& out) {
  const auto& g = gaussianTable();
  NoiseStream rng(seed);
  out.resize(radiance.size());
  for (std::size_t i = 0; i < radiance.size(); ++i) {
    const float I = radiance[i] * static_cast<float>(s.exposure);
    const float sigma =
        std::sqrt(static_cast<float>(s.colorReadNoise * s.colorReadNoise + s.colorShotNoise * I));
    const float v = I + sigma * g[rng.next() >> 48];
    out[i] = static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
  }
}

void addColorNoise(const Rasterizer& r, const SensorOptions& s, std::uint64_t seed,
                   std::uint8_t* rgb) {
  const PixelRect& d = r.dirty();
  if (d.empty()) return;
  const auto& g = gaussianTable();
  NoiseStream rng(seed);
  const float read2 = static_cast<float>(s.colorReadNoise * s.colorReadNoise);
  const float shot = static_cast<float>(s.colorShotNoise);
  for (int y = d.y0; y < d.y1; ++y) {
    for (int x = d.x0; x < d.x1; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * r.width() + x;
      if (r.surface()[i] == kNoSurface) continue;
      std::uint8_t* p = rgb + i * 3;
      const std::uint64_t bits = rng.next();
      for (int k = 0; k < 3; ++k) {
        const float I = p[k];
        const float v = I + std::sqrt(read2 + shot * I) * g[(bits >> (16 * k)) & 0xFFFF];
        p[k] = static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
      }
    }
  }
}

MotionBlur::MotionBlur(const SensorOptions& s, std::size_t bytes) : m_exposureMs(s.motionBlurMs) {
  if (on()) m_sum.resize(bytes);
}

void MotionBlur::clear() noexcept {
  std::fill(m_sum.begin(), m_sum.end(), 0.0f);
}

void MotionBlur::add(const std::uint8_t* rgb) noexcept {
  for (std::size_t i = 0; i < m_sum.size(); ++i) m_sum[i] += static_cast<float>(rgb[i]);
}

void MotionBlur::average(std::uint8_t* rgb) const noexcept {
  for (std::size_t i = 0; i < m_sum.size(); ++i)
    rgb[i] = static_cast<std::uint8_t>(std::clamp(m_sum[i] / kSamples + 0.5f, 0.0f, 255.0f));
}

}  // namespace nasion::sim
