// The one place a capture backend is chosen: a recording played back, or a live Azure Kinect
// (hal/camera/k4a, with libk4a loaded at run time). Callers see only CaptureSource.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal {

enum class SourceKind : std::uint8_t { Recorded, Live };

struct SourceSpec {
  SourceKind kind = SourceKind::Recorded;
  std::string path;           // Recorded: the .mkv file
  std::string serial;         // Live: the device's serial number (empty: the first one)
  DeviceConfig config;        // Live: the modes to start
  std::size_t poolDepth = 4;  // capture buffers the source owns
};

// Opens the source; errors name the file or device. A live source where the backend is not
// built says so and what to do instead.
core::Expected<std::unique_ptr<CaptureSource>> openCaptureSource(const SourceSpec& spec);

// Whether live devices can be opened: the build has the k4a backend and libk4a loads (the SDK's
// soname, or NASION_K4A_LIBRARY) with every function it needs. The error says why not.
core::Status liveCapturesStatus();
// The live devices attached now, read through libk4a (each opened, read and closed; one in use
// by another process is listed as not openable). An error when libk4a does not load.
core::Expected<std::vector<AttachedDevice>> listLiveDevices();
bool liveCapturesAvailable() noexcept;

}  // namespace nasion::hal
