#include "Reference.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "nasion/sim/sensor/Noise.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"

namespace nasion::sim {

std::string referenceCsv(const SessionOptions& o, double durationS,
                         const DeviceRenderer::PoseAt& poseAt) {
  using core::Se3;
  using core::Vec3;
  constexpr double kDeg = std::numbers::pi / 180.0;
  // An NDI-like optical tracker: its own frame (the camera bar 1.4 m away, to the side and
  // above), a marker on the forehead, its own clock and rate, noise, and lost frames.
  const Se3 ndi_T_ref = Se3(core::Quat(Eigen::AngleAxisd(35 * kDeg, Vec3::UnitY()) *
                                       Eigen::AngleAxisd(-20 * kDeg, Vec3::UnitX())),
                            Vec3(-600.0, 350.0, 1400.0));
  const Se3 head_T_marker(core::Quat(Eigen::AngleAxisd(10 * kDeg, Vec3::UnitX())),
                          Vec3(0.0, 5.0, 60.0));
  NoiseStream rng(o.seed ^ 0x4E4449ull);
  const auto& g = gaussianTable();
  std::string ref = std::string(core::kPoseCsvHeader) + "\n";
  char row[256];
  const auto samples = static_cast<std::uint64_t>(std::floor(durationS * o.referenceRateHz + 1e-9));
  for (std::uint64_t seq = 0; seq < samples; ++seq) {
    const double t = static_cast<double>(seq) / o.referenceRateHz;
    Se3 h, torso;
    poseAt(t, h, torso);
    core::PoseRow pr;
    pr.tUs = static_cast<std::int64_t>(std::llround((t + o.referenceClockOffsetMs * 1e-3) * 1e6));
    pr.seq = seq;
    const bool lost = rng.uniform() < o.referenceDropProbability;
    pr.valid = !lost;
    std::snprintf(pr.status, sizeof pr.status, lost ? "MISSING" : "REFERENCE");
    core::Vec6 noise;
    for (int i = 0; i < 6; ++i) noise[i] = g[rng.next() >> 48];
    noise.head<3>() *= o.referenceNoiseMm;
    noise.tail<3>() *= o.referenceNoiseDeg * kDeg;
    pr.ref_T_head = lost ? Se3() : Se3::exp(noise) * (ndi_T_ref * h * head_T_marker);
    const std::size_t len = core::formatPoseRow(pr, row, sizeof row);
    ref.append(row, len);
    ref += '\n';
  }
  return ref;
}

}  // namespace nasion::sim
