// The tracker's motion memory: the last valid poses and a smoothed velocity, from which it
// predicts the next frame's pose (constant velocity in the tangent space); and the acquisition
// seed, a pose to look around in the next frame that is not a prediction.
#pragma once

#include <cstdint>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::track {

class MotionModel {
 public:
  // The pose at tUs, false when there is none within maxAgeS of the last one.
  bool predict(std::int64_t tUs, double maxAgeS, core::Se3& out) const noexcept;
  // A valid pose at tUs: updates the velocity.
  void remember(std::int64_t tUs, const core::Se3& ref_T_head) noexcept;
  // Forgets the motion (the seed stays).
  void reset() noexcept;

  void setSeed(std::int64_t tUs, const core::Se3& ref_T_head) noexcept;
  void clearSeed() noexcept { m_hasSeed = false; }
  // The seed, when set at a time not after tUs and within maxAgeS of it.
  bool seedAt(std::int64_t tUs, double maxAgeS, core::Se3& out) const noexcept;

 private:
  // Beyond this the head is held where it was last seen: extrapolating a velocity through a
  // long gap drives the prediction off the face.
  static constexpr double kMaxExtrapolationS = 0.1;
  bool m_hasLast = false, m_hasPrev = false;
  std::int64_t m_lastUs = 0, m_prevUs = 0;
  core::Se3 m_last, m_prev;
  core::Vec6 m_velocity = core::Vec6::Zero();  // smoothed, S_ref tangent per second
  bool m_hasSeed = false;
  std::int64_t m_seedUs = 0;
  core::Se3 m_seed;
};

}  // namespace nasion::track
