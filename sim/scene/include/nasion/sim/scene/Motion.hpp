// Head motion presets of the study (ARCHITECTURE.md, section 1) as exact, smooth trajectories.
//
// A trajectory gives the head's motion relative to its neutral pose: a rotation about a pivot near
// the top of the neck (in S_head) and a translation in S_ref. DoF names are the study's: sway
// (S_ref x, lateral), heave (S_ref y, vertical), surge (S_ref z, towards the cameras); roll about
// the head's anterior axis, pitch about its lateral axis, yaw about its superior axis.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::sim {

enum class Preset : std::uint8_t { Facescan, Protocol, Random, Still };
const char* toString(Preset p) noexcept;
core::Expected<Preset> parsePreset(std::string_view text);

struct HeadMotion {
  core::Vec3 translationMm = core::Vec3::Zero();  // S_ref: sway, heave, surge
  double rollRad = 0, pitchRad = 0, yawRad = 0;   // about the head's y, x, z axes
};

class Trajectory {
 public:
  // seed only matters for Random.
  static Trajectory make(Preset preset, std::uint64_t seed);
  // The preset's natural length (s); sessions may be cut shorter or run longer (the motion
  // then holds its last value... Random and Still continue indefinitely).
  double naturalDurationS() const noexcept { return m_durationS; }
  HeadMotion at(double tS) const noexcept;
  // Which DoF the preset drives at time t ("sway", ..., "pitch+yaw", "rolls", "still", "random").
  const char* segmentAt(double tS) const noexcept;

 private:
  struct Segment {
    double startS, durationS;
    const char* name;
    double sway, heave, surge, roll, pitch, yaw;  // amplitudes (mm, rad)
    int kind;  // 0: one cycle 0 -> +A -> 0 -> -A -> 0; 1: circle (yaw sin, pitch cos) CW; 2: CCW
    int cycles;
  };
  Preset m_preset = Preset::Still;
  double m_durationS = 0;
  std::vector<Segment> m_segments;
  struct Wave {
    double amp, freqHz, phase;
  };
  std::vector<Wave> m_random;  // 6 DoF x 3 sinusoids
};

// The pivot of head rotations in S_head (mm): about 80 mm behind and 75 mm below the nasion,
// near the atlanto-occipital joint.
inline const core::Vec3 kNeckPivotMm{0.0, -80.0, -75.0};

// ref_T_head of the neutral pose: nasion at (177.5, 0, distance) between the cameras, facing them.
core::Se3 neutralPose(double distanceMm) noexcept;

// ref_T_head for a motion, given the neutral pose.
core::Se3 applyMotion(const core::Se3& ref_T_neutral, const HeadMotion& m) noexcept;

}  // namespace nasion::sim
