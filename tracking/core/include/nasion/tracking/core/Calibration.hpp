// An Azure Kinect device's factory calibration (the calibration.json that the device stores and
// that k4arecorder attaches to every recording), and its conversion to per-mode pixel intrinsics.
//
// Facts from the SDK (src/calibration/calibration.c,
// src/transformation/mode_specific_calibration.c):
// - CalibrationInformation.Cameras[] holds one entry per camera, found by Location:
//   "CALIBRATION_CameraLocationD0" (depth) and "CALIBRATION_CameraLocationPV0" (color).
// - Intrinsics.ModelParameters are normalised to the raw sensor (SensorWidth x SensorHeight:
//   1024x1024 for depth, 4096x3072 for color) with (0, 0) at the corner of the top-left pixel.
// - Rt maps depth-camera coordinates into this camera's (world = depth camera). Rotation is
//   row-major 3x3; Translation is in metres in the file and in millimetres here.
// - MetricRadius <= 1e-4 means "not estimated"; the SDK then uses 1.7.
#pragma once

#include <string>
#include <string_view>

#include "nasion/tracking/core/CameraModel.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

// Both enums follow the SDK's k4a_depth_mode_t / k4a_color_resolution_t order (without OFF).
enum class DepthMode { Nfov2x2Binned, NfovUnbinned, Wfov2x2Binned, WfovUnbinned, PassiveIr };
enum class ColorResolution { R720p, R1080p, R1440p, R1536p, R2160p, R3072p };

inline constexpr DepthMode kAllDepthModes[] = {DepthMode::Nfov2x2Binned, DepthMode::NfovUnbinned,
                                               DepthMode::Wfov2x2Binned, DepthMode::WfovUnbinned,
                                               DepthMode::PassiveIr};
inline constexpr ColorResolution kAllColorResolutions[] = {
    ColorResolution::R720p,  ColorResolution::R1080p, ColorResolution::R1440p,
    ColorResolution::R1536p, ColorResolution::R2160p, ColorResolution::R3072p};

const char* toString(DepthMode m) noexcept;        // e.g. "NFOV_UNBINNED", the SDK's names
const char* toString(ColorResolution r) noexcept;  // e.g. "1080P"

// One camera as stored in calibration.json: normalised intrinsics (width/height = raw sensor
// size) and its pose relative to the depth camera.
struct RawCamera {
  Intrinsics normalized;
  Se3 camera_T_depth;  // mm
};

struct DeviceCalibration {
  RawCamera depth;
  RawCamera color;
  std::string serial;  // Metadata.SerialId when present, else empty

  // color_T_depth maps depth-camera points (mm) into the color camera.
  const Se3& color_T_depth() const noexcept { return color.camera_T_depth; }
};

// Parses calibration.json text. `source` names the file (or attachment) in error messages, which
// also name the JSON path of the bad or missing field, e.g.
//   "master.mkv:calibration.json: CalibrationInformation.Cameras[1].Intrinsics.ModelParameters:
//    expected 14 numbers, found 12".
Expected<DeviceCalibration> parseK4aCalibration(std::string_view json, std::string_view source);

// Writes a calibration in the device's format (what the synthetic generator and the recorder
// attach to recordings). The SDK's reader also requires the two InertialSensors entries; nasion
// does not model the IMU, so a nominal IMU block (identity mixing, zero bias, the IMU axes of a
// retail unit) is written. parseK4aCalibration(toK4aCalibrationJson(c)) reproduces c to ~1e-15.
std::string toK4aCalibrationJson(const DeviceCalibration& c);

// Per-mode pixel intrinsics with the SDK's crop/scale rule:
//   cx_px = cx * W_binned - crop_x - 0.5,  fx_px = fx * W_binned  (same for y with H).
// Errors when the raw camera's sensor size is not what the SDK expects.
Expected<Intrinsics> depthModeIntrinsics(const RawCamera& depth, DepthMode mode);
Expected<Intrinsics> colorModeIntrinsics(const RawCamera& color, ColorResolution resolution);

// Image size of a mode in pixels.
struct ImageSize {
  int width = 0;
  int height = 0;
};
ImageSize imageSize(DepthMode mode) noexcept;
ImageSize imageSize(ColorResolution resolution) noexcept;

}  // namespace nasion::core
