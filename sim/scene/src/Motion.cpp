#include "nasion/sim/scene/Motion.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "nasion/tracking/core/Random.hpp"

namespace nasion::sim {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Eases a phase in [0, 1] so that velocity is zero at both ends: x - sin(2 pi x) / (2 pi).
double ease(double x) noexcept {
  return x - std::sin(kTwoPi * x) / kTwoPi;
}

}  // namespace

const char* toString(Preset p) noexcept {
  switch (p) {
    case Preset::Facescan:
      return "facescan";
    case Preset::Protocol:
      return "protocol";
    case Preset::Random:
      return "random";
    case Preset::Still:
      return "still";
  }
  return "?";
}

core::Expected<Preset> parsePreset(std::string_view text) {
  for (Preset p : {Preset::Facescan, Preset::Protocol, Preset::Random, Preset::Still}) {
    if (text == toString(p)) return p;
  }
  return core::makeError("--preset: expected facescan, protocol, random or still, got '" +
                         std::string(text) + "'");
}

Trajectory Trajectory::make(Preset preset, std::uint64_t seed) {
  Trajectory t;
  t.m_preset = preset;
  double at = 1.0;  // every preset starts with 1 s held still (acquisition)
  const auto add = [&](const char* name, double dur, int kind, int cycles, double sway,
                       double heave, double surge, double roll, double pitch, double yaw) {
    t.m_segments.push_back({at, dur, name, sway, heave, surge, roll, pitch, yaw, kind, cycles});
    at += dur + 1.0;  // 1 s still between movements
  };
  switch (preset) {
    case Preset::Facescan:
      // The clinic's face scan (tracking/enroll/README.md): look straight, turn slowly to one
      // side and the other (about 40 deg), then up and down (about 20 deg); 19 s in all.
      add("straight", 2.0, 0, 1, 0, 0, 0, 0, 0, 0);
      add("turn", 8.0, 0, 1, 0, 0, 0, 0, 0, 40 * kDeg);
      add("nod", 6.0, 0, 1, 0, 0, 0, 0, 20 * kDeg, 0);
      break;
    case Preset::Protocol:
      // The study's protocol, one DoF at a time, then combined pitch+yaw circles both ways.
      add("sway", 6.0, 0, 1, 80, 0, 0, 0, 0, 0);
      add("surge", 6.0, 0, 1, 0, 0, 80, 0, 0, 0);
      add("heave", 6.0, 0, 1, 0, 60, 0, 0, 0, 0);
      add("roll", 6.0, 0, 1, 0, 0, 0, 25 * kDeg, 0, 0);
      add("pitch", 6.0, 0, 1, 0, 0, 0, 0, 25 * kDeg, 0);
      add("yaw", 6.0, 0, 1, 0, 0, 0, 0, 0, 40 * kDeg);
      add("pitch+yaw", 8.0, 1, 2, 0, 0, 0, 0, 20 * kDeg, 30 * kDeg);
      add("pitch+yaw", 8.0, 2, 2, 0, 0, 0, 0, 20 * kDeg, 30 * kDeg);
      break;
    case Preset::Random: {
      core::SplitMix64 rng{seed ^ 0x72616E646F6D0000ull};
      // Amplitude budget per DoF (sway, heave, surge mm; roll, pitch, yaw rad), split over three
      // sinusoids of 0.05-0.4 Hz: a seated subject's slow, smooth movements.
      const double budget[6] = {40, 25, 40, 12 * kDeg, 15 * kDeg, 25 * kDeg};
      for (double b : budget) {
        for (int k = 0; k < 3; ++k)
          t.m_random.push_back({b / 3.0, 0.05 + 0.35 * rng.uniform(), kTwoPi * rng.uniform()});
      }
      at = 31.0;
      break;
    }
    case Preset::Still:
      at = 11.0;
      break;
  }
  t.m_durationS = at - 1.0;
  return t;
}

HeadMotion Trajectory::at(double tS) const noexcept {
  HeadMotion m;
  if (m_preset == Preset::Random) {
    double v[6] = {};
    for (std::size_t d = 0; d < 6; ++d) {
      for (std::size_t k = 0; k < 3; ++k) {
        const Wave& w = m_random[d * 3 + k];
        // Starts at 0: sin(phase + ...) - sin(phase), faded in over the first second.
        v[d] += w.amp * (std::sin(w.phase + kTwoPi * w.freqHz * tS) - std::sin(w.phase));
      }
      v[d] *= tS < 1.0 ? ease(std::max(0.0, tS)) : 1.0;
    }
    m.translationMm = {v[0], v[1], v[2]};
    m.rollRad = v[3];
    m.pitchRad = v[4];
    m.yawRad = v[5];
    return m;
  }
  for (const Segment& s : m_segments) {
    if (tS < s.startS || tS >= s.startS + s.durationS) continue;
    const double x = (tS - s.startS) / s.durationS;
    if (s.kind == 0) {
      const double a = std::sin(kTwoPi * ease(x) * s.cycles);
      m.translationMm = {s.sway * a, s.heave * a, s.surge * a};
      m.rollRad = s.roll * a;
      m.pitchRad = s.pitch * a;
      m.yawRad = s.yaw * a;
    } else {
      // A circle of the face, starting and ending at rest: yaw = A sin(th), pitch = B (1 - cos th)
      // would leave the centre; instead the radius eases in and out.
      const double th = kTwoPi * ease(x) * s.cycles * (s.kind == 1 ? 1.0 : -1.0);
      const double r = std::sin(std::numbers::pi * x);
      m.yawRad = s.yaw * r * std::sin(th);
      m.pitchRad = s.pitch * r * std::cos(th);
    }
    return m;
  }
  return m;
}

const char* Trajectory::segmentAt(double tS) const noexcept {
  if (m_preset == Preset::Random) return "random";
  for (const Segment& s : m_segments) {
    if (tS >= s.startS && tS < s.startS + s.durationS) return s.name;
  }
  return "still";
}

core::Se3 neutralPose(double distanceMm) noexcept {
  // S_head RAS -> S_ref (x right, y down, z forward): right -> -x, anterior -> -z, superior -> -y.
  core::Mat3 R;
  R << -1, 0, 0, 0, 0, -1, 0, -1, 0;
  return core::Se3(R, core::Vec3(177.5, 0.0, distanceMm));
}

core::Se3 applyMotion(const core::Se3& ref_T_neutral, const HeadMotion& m) noexcept {
  const core::Quat q = Eigen::AngleAxisd(m.yawRad, core::Vec3::UnitZ()) *
                       Eigen::AngleAxisd(m.pitchRad, core::Vec3::UnitX()) *
                       Eigen::AngleAxisd(m.rollRad, core::Vec3::UnitY()) * core::Quat::Identity();
  // Rotation about the pivot, in S_head: p -> R (p - c) + c.
  const core::Se3 neutral_T_head(q, kNeckPivotMm - (q * kNeckPivotMm));
  return core::Se3(core::Quat::Identity(), m.translationMm) * ref_T_neutral * neutral_T_head;
}

}  // namespace nasion::sim
