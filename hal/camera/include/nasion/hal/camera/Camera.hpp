// Camera-side value types shared by every camera backend (live, recorded) and by the
// recording writer: device modes, captures, and the counters a source reports.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "nasion/tracking/core/Calibration.hpp"

namespace nasion::hal {

using core::ColorResolution;
using core::DepthMode;

// The Azure Kinect's color formats (K4A_IMAGE_FORMAT_COLOR_*).
enum class ColorFormat : std::uint8_t { Mjpg, Nv12, Yuy2, Bgra };
enum class WiredSyncMode : std::uint8_t { Standalone, Master, Subordinate };

// What a device runs with, or what a recording was made with (k4a_record_configuration_t).
struct DeviceConfig {
  bool colorEnabled = true;
  ColorFormat colorFormat = ColorFormat::Mjpg;
  ColorResolution colorResolution = ColorResolution::R1080p;
  bool depthEnabled = true;  // the DEPTH track; false with PASSIVE_IR
  DepthMode depthMode = DepthMode::NfovUnbinned;
  bool irEnabled = true;
  int fps = 30;  // 5, 15 or 30
  WiredSyncMode syncMode = WiredSyncMode::Standalone;
  std::int64_t depthDelayOffColorUs = 0;         // depth capture time minus color capture time
  std::int64_t subordinateDelayOffMasterUs = 0;  // subordinates only
  bool imuEnabled = false;
};

struct DeviceInfo {
  std::string serial;
  std::string colorFirmware;  // "major.minor.iteration"
  std::string depthFirmware;
};

// A view of one image inside a pooled buffer. Depth and IR are uint16 in host byte order (the
// recording stores them big-endian; readers convert). Depth is in mm; 0 means invalid.
struct ImageView {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;  // bytes
  int width = 0;
  int height = 0;
  int strideBytes = 0;                 // 0 for compressed (MJPEG)
  std::int64_t deviceTimestampUs = 0;  // the device's own clock

  bool present() const noexcept { return data != nullptr && size != 0; }
  const std::uint16_t* u16() const noexcept {
    return reinterpret_cast<const std::uint16_t*>(data);  // depth/IR: aligned by the pool
  }
};

// One capture of one device: color + depth (+ IR) taken together.
struct Capture {
  ImageView color;
  ImageView depth;
  ImageView ir;
  std::int64_t deviceTimestampUs = 0;  // the capture's time: color's if present, else depth's
  std::int64_t hostTimestampNs = 0;    // CLOCK_MONOTONIC when the capture became available
  std::uint64_t sequence = 0;          // 0, 1, 2, ... per source
  std::uint32_t droppedBefore = 0;     // captures lost between the previous one and this one
};

// The frame period in microseconds.
inline std::int64_t framePeriodUs(int fps) noexcept {
  return fps > 0 ? 1'000'000 / fps : 0;
}

// Upper bound of one color frame's bytes, used to size pool buffers. MJPEG frames have no fixed
// size; the bound used is the uncompressed BGRA size, which a camera's JPEG never exceeds.
std::size_t maxColorBytes(const DeviceConfig& c) noexcept;
// Bytes of a depth (or IR) image: width x height x 2.
std::size_t depthBytes(const DeviceConfig& c) noexcept;
// Bytes of an uncompressed color image (0 for MJPEG) and its stride.
std::size_t rawColorBytes(const DeviceConfig& c) noexcept;
int colorStrideBytes(const DeviceConfig& c) noexcept;

const char* toString(ColorFormat f) noexcept;    // "MJPG", "NV12", "YUY2", "BGRA"
const char* toString(WiredSyncMode m) noexcept;  // "STANDALONE", "MASTER", "SUBORDINATE"

}  // namespace nasion::hal
