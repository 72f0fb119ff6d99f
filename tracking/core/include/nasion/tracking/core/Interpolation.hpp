// Pose interpolation in time and rotation averaging.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

// A pose stamped with a time in microseconds (device or mapped host time; the caller decides).
struct TimedPose {
  std::int64_t tUs = 0;
  Se3 pose;  // a_T_b at tUs
};

// Spherical linear interpolation on the shortest arc, q(alpha) = qa Exp(alpha Log(qa^-1 qb)).
// alpha in [0, 1] interpolates; outside it extrapolates along the same geodesic.
Quat slerp(const Quat& qa, const Quat& qb, double alpha) noexcept;

// The pose at tUs between two timed poses: slerp of rotation, linear interpolation of
// translation (decoupled, as ROS tf does). Extrapolation is allowed up to maxExtrapolationUs
// beyond either end; further than that, or when b is not later than a, returns nullopt.
std::optional<Se3> interpolatePose(const TimedPose& a, const TimedPose& b, std::int64_t tUs,
                                   std::int64_t maxExtrapolationUs = 0) noexcept;

// Weighted average of rotations: the unit quaternion maximising sum_i w_i (q . q_i)^2, i.e. the
// eigenvector of M = sum_i w_i q_i q_i^T with the largest eigenvalue (Markley et al., "Averaging
// quaternions", J. Guidance, Control, and Dynamics 30(4), 2007). Insensitive to the sign of each
// q_i. Weights must be >= 0; returns nullopt when the sizes differ, the input is empty or the
// weights sum to zero.
std::optional<Quat> averageRotations(std::span<const Quat> q,
                                     std::span<const double> weights) noexcept;

}  // namespace nasion::core
