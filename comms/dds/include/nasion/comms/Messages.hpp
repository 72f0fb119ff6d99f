// The box's messages as plain C++ values, mirroring comms/idl/Nasion.idl field for field. The
// rest of nasion builds these; only comms/ converts them to DDS samples (and includes DDS
// headers). Units and frames as in the IDL.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::comms {

// Same order as the IDL enums.
enum class TrackingStatus : std::uint8_t {
  Init,
  Tracking,
  Coasting,
  Lost,
  DegradedStereoOnly,
  DegradedDepthOnly,
  DegradedMonocular,
  Fault,
  CalibrationSuspect
};
enum class TrackingMethod : std::uint8_t { None, Fused, Stereo, Depth, Monocular, Marle };
enum class CameraRole : std::uint8_t { Master, Subordinate };
enum class SyncState : std::uint8_t { Unknown, Ok, NoCable, RolesWrong, Drifting };
enum class PipelineState : std::uint8_t {
  Boot,
  Discover,
  Acquire,
  Tracking,
  Coasting,
  Lost,
  Degraded,
  Fault
};

const char* toString(TrackingStatus s) noexcept;  // "TRACKING", "DEGRADED_STEREO_ONLY", ...
const char* toString(TrackingMethod m) noexcept;  // "FUSED", ...
const char* toString(PipelineState s) noexcept;
const char* toString(SyncState s) noexcept;

struct HeadPoseMsg {
  std::uint64_t seq = 0;  // set by the publisher
  std::uint64_t captureSequence = 0;
  std::int64_t deviceTimeUs = 0;
  std::int64_t hostMonotonicNs = 0;
  std::int64_t hostWallNs = 0;
  std::int64_t publishMonotonicNs = 0;  // set by the publisher
  bool valid = false;
  TrackingStatus status = TrackingStatus::Init;
  TrackingMethod method = TrackingMethod::None;
  core::Se3 ref_T_head;
  core::Mat6 covariance = core::Mat6::Zero();  // left perturbation [rho (mm); phi (rad)], S_ref
  float landmarkRmsPx = 0, icpRmsMm = 0, inlierRatio = 0;
  float latencyMs = 0;
};

struct TriggerEventMsg {
  std::uint64_t seq = 0;  // pulse number, from the GPIO stage
  std::int64_t kernelMonotonicNs = 0;
  std::int64_t deviceTimeUs = 0;
  std::int64_t publishMonotonicNs = 0;  // set by the publisher
  bool poseValid = false;
  float poseAgeMs = 0;
  TrackingStatus status = TrackingStatus::Init;
  core::Se3 ref_T_head;
};

struct CameraStatusMsg {
  char serial[17] = {};
  CameraRole role = CameraRole::Master;
  bool connected = false;
  std::uint16_t usbSpeedMbps = 0;
  float fps = 0;
  std::uint64_t drops = 0;
  char colorFirmware[17] = {};
  char depthFirmware[17] = {};
  bool syncJacksKnown = false, syncInCable = false, syncOutCable = false;
  std::uint32_t losses = 0, reopens = 0;
  float temperatureC = NAN;  // Celsius, the device's at its last capture; NAN unknown
};

struct DeviceStatusMsg {
  std::uint64_t seq = 0;  // set by the publisher
  std::int64_t deviceTimeUs = 0;
  std::int64_t publishMonotonicNs = 0;
  CameraStatusMsg cameras[2];
  SyncState sync = SyncState::Unknown;
  PipelineState state = PipelineState::Boot;
  char reason[65] = {};
  float cpuPercent = 0, latencyP50Ms = 0, latencyP99Ms = 0;
  std::uint64_t posesPublished = 0, triggersPublished = 0;
  float rigDisagreementMm = -1, rigDisagreementDeg = -1;
  bool calibrationSuspect = false;
};

struct NamedPointMsg {
  char name[17] = {};
  core::Vec3 pMm = core::Vec3::Zero();  // S_head
};

struct HeadModelMsg {
  static constexpr std::uint32_t kMaxPoints = 160;
  std::uint64_t seq = 0;
  std::int64_t deviceTimeUs = 0;
  std::int64_t publishMonotonicNs = 0;
  char subjectId[33] = {};
  std::uint32_t pointCount = 0;
  NamedPointMsg points[kMaxPoints];
};

// The operator's command (nasion/command): confirm the coil on target with the head where it is
// now (optionally with the target point and the motion limits that hold from then on), or
// release (the interlock goes low until the next confirmation).
enum class CommandKind : std::uint8_t { Confirm, Release };
const char* toString(CommandKind k) noexcept;  // "CONFIRM", "RELEASE"

struct CommandMsg {
  std::uint64_t seq = 0;                // the sender's
  std::int64_t publishMonotonicNs = 0;  // set by the writer
  CommandKind kind = CommandKind::Confirm;
  bool hasTarget = false;
  core::Vec3 targetInHeadMm = core::Vec3::Zero();  // S_head
  bool hasLimits = false;
  double maxMotionMm = 0, maxMotionDeg = 0;
  char operatorName[33] = {};  // who, for the record (as the console says; not authenticated)
};

// Copies a C string into a fixed field, truncating; always NUL-terminated.
template <std::size_t N>
void setText(char (&dst)[N], const char* src) noexcept {
  std::size_t i = 0;
  for (; src != nullptr && src[i] != '\0' && i + 1 < N; ++i) dst[i] = src[i];
  dst[i] = '\0';
}

// The pose covariance in ROS order (geometry_msgs/PoseWithCovariance: x, y, z, rotation about
// fixed X, Y, Z; metres and radians). Our left perturbation [rho; phi] of T gives a position
// error dp = rho - [t]x phi and a rotation error dtheta = phi (both in S_ref), so
// Sigma_ros = A Sigma A^T with A = [[I, -[t]x], [0, I]], then mm -> m on the position block.
std::array<double, 36> rosCovariance(const core::Se3& ref_T_head, const core::Mat6& sigma) noexcept;

}  // namespace nasion::comms
