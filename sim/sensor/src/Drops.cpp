#include "nasion/sim/sensor/Noise.hpp"
#include "nasion/sim/sensor/Sensor.hpp"

namespace nasion::sim {

bool dropped(std::span<const DropWindow> drops, double randomDropProbability, std::uint64_t seed,
             int device, double tS, std::int64_t frame) {
  for (const DropWindow& d : drops) {
    if (d.device == device && tS >= d.startS && tS < d.startS + d.durationS) return true;
  }
  if (device == 1 && randomDropProbability > 0) {
    NoiseStream r(seed ^ 0xD509ull ^ (static_cast<std::uint64_t>(frame) << 24));
    return r.uniform() < randomDropProbability;
  }
  return false;
}

}  // namespace nasion::sim
