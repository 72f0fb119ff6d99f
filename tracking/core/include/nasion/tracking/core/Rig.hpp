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

// The rig a box can have: the two color cameras between kMinBaselineMm and kMaxBaselineMm apart
// (the study's is 355 mm), unit quaternions (within kMaxQuatNormError), two different serials.
inline constexpr double kMinBaselineMm = 100;
inline constexpr double kMaxBaselineMm = 1000;
inline constexpr double kMaxQuatNormError = 1e-6;

// `source` names the file in error messages, which also name the bad or missing field.
Expected<RigCalibration> parseRig(std::string_view json, std::string_view source);

// Whether the rig describes these two devices: serials[0] is the master's (its recording's or
// device's serial), serials[1] the subordinate's, each named by where[d] in the error (a
// recording's path, or "the master device"). An empty serial is unknown and not checked. Refused
// with the field named: rig.json's master.serial or subordinate.serial that is another device's,
// or the two swapped (the recordings' roles do not match the rig's).
Status checkRigSerials(const RigCalibration& rig, std::string_view rigSource,
                       const std::string serials[2], const std::string where[2]);
std::string serializeRig(const RigCalibration& rig);

Expected<RigCalibration> loadRig(const std::string& path);
Status saveRig(const RigCalibration& rig, const std::string& path);

}  // namespace nasion::core
