#include "nasion/comms/Messages.hpp"

namespace nasion::comms {

const char* toString(TrackingStatus s) noexcept {
  switch (s) {
    case TrackingStatus::Init:
      return "INIT";
    case TrackingStatus::Tracking:
      return "TRACKING";
    case TrackingStatus::Coasting:
      return "COASTING";
    case TrackingStatus::Lost:
      return "LOST";
    case TrackingStatus::DegradedStereoOnly:
      return "DEGRADED_STEREO_ONLY";
    case TrackingStatus::DegradedDepthOnly:
      return "DEGRADED_DEPTH_ONLY";
    case TrackingStatus::DegradedMonocular:
      return "DEGRADED_MONOCULAR";
    case TrackingStatus::Fault:
      return "FAULT";
    case TrackingStatus::CalibrationSuspect:
      return "CALIBRATION_SUSPECT";
  }
  return "?";
}

const char* toString(TrackingMethod m) noexcept {
  switch (m) {
    case TrackingMethod::None:
      return "NONE";
    case TrackingMethod::Fused:
      return "FUSED";
    case TrackingMethod::Stereo:
      return "STEREO";
    case TrackingMethod::Depth:
      return "DEPTH";
    case TrackingMethod::Monocular:
      return "MONOCULAR";
    case TrackingMethod::Marle:
      return "MARLE";
  }
  return "?";
}

const char* toString(PipelineState s) noexcept {
  switch (s) {
    case PipelineState::Boot:
      return "BOOT";
    case PipelineState::Discover:
      return "DISCOVER";
    case PipelineState::Acquire:
      return "ACQUIRE";
    case PipelineState::Tracking:
      return "TRACKING";
    case PipelineState::Coasting:
      return "COASTING";
    case PipelineState::Lost:
      return "LOST";
    case PipelineState::Degraded:
      return "DEGRADED";
    case PipelineState::Fault:
      return "FAULT";
  }
  return "?";
}

const char* toString(SyncState s) noexcept {
  switch (s) {
    case SyncState::Unknown:
      return "UNKNOWN";
    case SyncState::Ok:
      return "OK";
    case SyncState::NoCable:
      return "NO_CABLE";
    case SyncState::RolesWrong:
      return "ROLES_WRONG";
    case SyncState::Drifting:
      return "DRIFTING";
  }
  return "?";
}

const char* toString(CommandKind k) noexcept {
  switch (k) {
    case CommandKind::Confirm:
      return "CONFIRM";
    case CommandKind::Release:
      return "RELEASE";
  }
  return "?";
}

std::array<double, 36> rosCovariance(const core::Se3& T, const core::Mat6& sigma) noexcept {
  core::Mat6 A = core::Mat6::Identity();
  A.topRightCorner<3, 3>() = -core::hat(T.translation());
  core::Mat6 S = A * sigma * A.transpose();
  core::Mat6 scale = core::Mat6::Identity();
  scale.topLeftCorner<3, 3>() *= 1e-3;  // mm -> m
  S = scale * S * scale;
  std::array<double, 36> out{};
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c)
      out[static_cast<std::size_t>(r) * 6 + static_cast<std::size_t>(c)] = S(r, c);
  }
  return out;
}

}  // namespace nasion::comms
