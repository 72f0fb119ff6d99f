// A small two-device session for the libk4a double's tests: master.mkv and subordinate.mkv,
// 720p MJPG colour (placeholder bytes: nothing here decodes them) and NFOV 2x2-binned depth at
// 30 fps, with the calibration fixtures attached and wired-sync roles, written with MkvWriter.
#pragma once

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "nasion/hal/camera/mkv/MkvWriter.hpp"

namespace nasion::test {

inline constexpr const char* kMasterSerial = "000111211112";
inline constexpr const char* kSubordinateSerial = "000222311112";
inline constexpr std::int64_t kFirstUs = 200'000;  // the master's first capture, device time
inline constexpr std::int64_t kRecordedSubDelayUs = 160;

inline std::string readText(const std::string& path) {
  std::ifstream f(path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

inline hal::DeviceConfig tinyConfig(bool master) {
  hal::DeviceConfig c;
  c.colorResolution = core::ColorResolution::R720p;
  c.depthMode = core::DepthMode::Nfov2x2Binned;
  c.irEnabled = false;
  c.fps = 30;
  c.syncMode = master ? hal::WiredSyncMode::Master : hal::WiredSyncMode::Subordinate;
  c.subordinateDelayOffMasterUs = master ? 0 : kRecordedSubDelayUs;
  return c;
}

// `frames` captures per device, 33 333 us apart; the colour bytes carry the frame's index.
inline bool writeTinySession(const std::string& dir, int frames) {
  for (int d = 0; d < 2; ++d) {
    hal::mkv::RecordingSpec spec;
    spec.config = tinyConfig(d == 0);
    spec.device = {d == 0 ? kMasterSerial : kSubordinateSerial, "1.6.110", "1.6.79"};
    spec.calibrationJson = readText(std::string(NASION_TEST_DATA_DIR) + "/calibration/k4a-device-" +
                                    (d == 0 ? "a" : "b") + ".json");
    spec.uidSeed = 7 + static_cast<std::uint64_t>(d);
    auto w = hal::mkv::MkvWriter::create(dir + (d == 0 ? "/master.mkv" : "/subordinate.mkv"), spec);
    if (!w.ok()) return false;
    std::vector<std::uint8_t> color(600);
    std::vector<std::uint16_t> depth(320 * 288);
    for (int i = 0; i < frames; ++i) {
      const std::int64_t t =
          kFirstUs + std::int64_t{i} * 33'333 + (d == 0 ? 0 : kRecordedSubDelayUs);
      color[0] = 0xFF;
      color[1] = 0xD8;
      color[2] = static_cast<std::uint8_t>(i);
      for (std::size_t k = 0; k < depth.size(); ++k) depth[k] = static_cast<std::uint16_t>(500 + i);
      hal::Capture c;
      c.color = {color.data(), color.size(), 1280, 720, 0, t};
      c.depth = {
          reinterpret_cast<const std::uint8_t*>(depth.data()), depth.size() * 2, 320, 288, 640, t};
      c.deviceTimestampUs = t;
      if (!(*w)->writeCapture(c).ok()) return false;
    }
    if (!(*w)->close().ok()) return false;
  }
  return true;
}

}  // namespace nasion::test
