// The NDI-like marker tracker of reference.csv (sim/README.md).
#pragma once

#include <string>

#include "nasion/sim/session/Device.hpp"
#include "nasion/sim/session/Session.hpp"

namespace nasion::sim {

// Pose CSV of the tracker over the session's first durationS seconds, at o.referenceRateHz.
std::string referenceCsv(const SessionOptions& o, double durationS,
                         const DeviceRenderer::PoseAt& poseAt);

}  // namespace nasion::sim
