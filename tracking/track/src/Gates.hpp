// The tracker's gates: a pose that fails one is published as not valid, never as a wrong valid
// pose (ARCHITECTURE.md, section 3). Private to the tracker; limits from TrackerConfig.
#pragma once

#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::track {

// The first gate the pose fails, "" when it passes them all, in this order: landmark
// reprojection RMS, depth RMS, depth inlier ratio, then (allGates: the box's methods; the study's
// methods put out a pose whenever they find the face, as in the study) the position sigma and,
// with a prediction, the jump from it.
const char* failedGate(const TrackerConfig& c, const Quality& q, double sigmaMm, bool allGates,
                       const Se3& ref_T_head, const Se3* predicted) noexcept;

// The landmark reprojection gate alone.
bool failsLandmarkGate(const TrackerConfig& c, const Quality& q) noexcept;

// The fused method's depth-only fallback: a solution under the tighter fallback limits.
bool passesFallbackGates(const TrackerConfig& c, const fusion::SolveResult& depthOnly) noexcept;

// An acquisition whose landmarks failed their gate but whose depth passed every depth gate (the
// landmarks were fitted at half resolution; the depth still found the face).
bool failedOnlyLandmarkGate(const TrackerConfig& c, const Quality& q, double sigmaMm) noexcept;

}  // namespace nasion::track
