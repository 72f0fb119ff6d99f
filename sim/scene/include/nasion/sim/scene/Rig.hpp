// The simulated rig: two Azure Kinects as the study mounts them (coplanar, 355 mm apart
// horizontally, master = left = S_ref), each with the factory calibration of a retail unit
// (scene/data/kinect-*.json, embedded in the library, so the generator reads no data files), and
// the devices' timing in wired-sync mode.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Rig.hpp"

namespace nasion::sim {

// The devices' calibrations (parsed and as the JSON attached to each recording) and ref_T_sub.
struct Rig {
  core::DeviceCalibration device[2];
  std::string calibrationJson[2];
  std::string serial[2];
  core::RigCalibration calibration;
};
// ref_T_sub: the subordinate's pose instead of the default rig's (`nasion synth
// --subordinate-pose`).
core::Expected<Rig> makeRig(const std::optional<core::Se3>& ref_T_sub = std::nullopt);

// Master device timestamp (us) of frame k; the subordinate's is 160 us later (the SDK's
// recommended subordinate delay: the two depth cameras' laser pulses never overlap).
inline constexpr std::int64_t kFirstTimestampUs = 500'000;
inline constexpr std::int64_t kSubordinateDelayUs = 160;
inline std::int64_t frameTimestampUs(std::int64_t k) noexcept {
  return kFirstTimestampUs + (k * 1'000'000 + 15) / 30;
}

}  // namespace nasion::sim
