#include <algorithm>
#include <cmath>
#include <numbers>

#include "nasion/sim/sensor/Noise.hpp"
#include "nasion/sim/sensor/Sensor.hpp"

namespace nasion::sim {

void senseDepth(const DepthScene& in, const SensorOptions& s, std::uint64_t seed,
                std::uint16_t* depthMm, std::uint16_t* ir) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const auto& g = gaussianTable();
  NoiseStream rng(seed);
  const float cosMax = static_cast<float>(std::cos(s.depthMaxIncidenceDeg * kDeg));
  const int w = in.width, h = in.height;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      float z = in.zMm[i];
      const std::uint64_t r = rng.next();
      if (z <= 0 || in.rays[i].z() == 0 || in.cosIncidence[i] < cosMax) {
        depthMm[i] = 0;
        ir[i] = static_cast<std::uint16_t>(20 + (r & 15));
        continue;
      }
      // Flying pixels: a ToF pixel straddling a depth edge mixes the two surfaces' returns.
      float zn = z, zf = z;
      if (x > 0 && x < w - 1 && y > 0 && y < h - 1) {
        for (const std::size_t j :
             {i - 1, i + 1, i - static_cast<std::size_t>(w), i + static_cast<std::size_t>(w)}) {
          const float v = in.zMm[j] > 0 ? in.zMm[j] : z;
          zn = std::min(zn, v);
          zf = std::max(zf, v);
        }
      }
      const double u = static_cast<double>(r >> 40) * 0x1.0p-24;
      if (zf - zn > static_cast<float>(s.flyingJumpMm) && u < s.flyingProbability)
        z = zn + static_cast<float>(static_cast<double>((r >> 8) & 0xFFFF) / 65535.0) * (zf - zn);
      else if (in.skin[i])
        z += static_cast<float>(s.depthSkinBiasMm);
      const float zm = z * 1e-3f;
      const float sigma = static_cast<float>(s.depthNoiseAMm + s.depthNoiseBMm * zm * zm);
      z += sigma * g[r & 0xFFFF];
      const float q = std::round(z);
      depthMm[i] = (q < static_cast<float>(s.depthMinMm) || q > static_cast<float>(s.depthMaxMm))
                       ? 0
                       : static_cast<std::uint16_t>(q);
      // Active IR amplitude: albedo x cos(incidence) / range^2, with 3 % noise.
      const float rho = in.skin[i] ? 0.55f : 0.65f;
      const float a = 2200.0f * rho * in.cosIncidence[i] / std::max(0.05f, zm * zm);
      ir[i] = static_cast<std::uint16_t>(
          std::clamp(a * (1.0f + 0.03f * g[(r >> 16) & 0xFFFF]), 0.0f, 65535.0f));
    }
  }
}

}  // namespace nasion::sim
