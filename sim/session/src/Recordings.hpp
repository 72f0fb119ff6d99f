// The session writers' shared steps (private to sim/session): both devices' recordings as
// k4arecorder writes them in wired-sync mode, and one capture into a recording.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "nasion/hal/camera/mkv/MkvWriter.hpp"
#include "nasion/sim/scene/Rig.hpp"
#include "nasion/sim/session/Session.hpp"

namespace nasion::sim {

using Recordings = std::array<std::unique_ptr<hal::mkv::MkvWriter>, 2>;

// master.mkv and subordinate.mkv in o.outDir; the master carries the trigger track.
core::Status openRecordings(const SessionOptions& o, const Rig& rig, Recordings& writer);

// One capture at device time tUs: the color image (RGB, stride 3 x width) as MJPEG at
// jpegQuality with a restart marker every MCU row, depth and IR (width x height of Kd).
core::Status writeCapture(const std::uint8_t* rgb, const core::Intrinsics& Kc,
                          const std::uint16_t* depthMm, const std::uint16_t* ir,
                          const core::Intrinsics& Kd, int jpegQuality, std::int64_t tUs,
                          std::int64_t frame, hal::mkv::MkvWriter& writer);

}  // namespace nasion::sim
