// The stereo rig: two Azure Kinects, the master's color camera being the reference frame S_ref.
// Stored in a session directory as rig.json; format documented in tracking/core/README.md.
#pragma once

#include <string>
#include <string_view>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

struct RigDevice {
  std::string serial;  // the device's serial number, as in its calibration Metadata.SerialId
  Se3 color_T_depth;   // from the device's factory calibration, mm
};

struct RigCalibration {
  Se3 ref_T_sub;  // subordinate color camera -> master color camera (S_ref), mm
  RigDevice master;
  RigDevice subordinate;

  // Depth camera of each device -> S_ref.
  Se3 ref_T_masterDepth() const noexcept { return master.color_T_depth; }
  Se3 ref_T_subDepth() const noexcept { return ref_T_sub * subordinate.color_T_depth; }
};

inline constexpr int kRigFormatVersion = 1;

// `source` names the file in error messages, which also name the bad or missing field.
Expected<RigCalibration> parseRig(std::string_view json, std::string_view source);
std::string serializeRig(const RigCalibration& rig);

Expected<RigCalibration> loadRig(const std::string& path);
Status saveRig(const RigCalibration& rig, const std::string& path);

}  // namespace nasion::core
