// Writes small Azure Kinect recordings with known content for the playback tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "nasion/hal/camera/jpeg/Jpeg.hpp"
#include "nasion/hal/camera/mkv/MkvWriter.hpp"

namespace nasion::hal::test {

inline std::string tempPath(const std::string& name) {
  return ::testing::TempDir() + "/" + name;
}

inline constexpr std::int64_t kStartUs = 1'234'567;  // device time of the first capture

// The depth value at (x, y) of capture k (host order; fits 14 bits like real depth).
inline std::uint16_t depthValue(int x, int y, int k) {
  return static_cast<std::uint16_t>((x + 3 * y + 7 * k) & 0x3FFF);
}
inline std::uint16_t irValue(int x, int y, int k) {
  return static_cast<std::uint16_t>((5 * x + y + 11 * k) & 0xFFFF);
}

// A real JPEG for the color size with the capture index appended after EOI (decoders ignore
// trailing bytes), so every frame is distinct and decodable.
inline std::vector<std::uint8_t> mjpegFrame(int width, int height, int k) {
  static std::vector<std::uint8_t> base;
  static int bw = 0, bh = 0;
  if (bw != width || bh != height) {
    std::vector<std::uint8_t> gray(static_cast<std::size_t>(width) * height);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x)
        gray[static_cast<std::size_t>(y) * width + x] = static_cast<std::uint8_t>((x ^ y) & 0xFF);
    }
    base = jpeg::encode(gray.data(), width, height, width, jpeg::PixelFormat::Gray8, 70);
    bw = width;
    bh = height;
  }
  std::vector<std::uint8_t> f = base;
  for (int i = 0; i < 4; ++i) f.push_back(static_cast<std::uint8_t>(k >> (8 * i)));
  return f;
}

inline std::vector<std::uint8_t> rawColorFrame(const DeviceConfig& c, int k) {
  std::vector<std::uint8_t> f(rawColorBytes(c));
  for (std::size_t i = 0; i < f.size(); ++i)
    f[i] = static_cast<std::uint8_t>(i * 13 + static_cast<std::size_t>(k));
  return f;
}

struct Frames {
  std::vector<std::uint8_t> color;
  std::vector<std::uint16_t> depth, ir;
};

inline Frames framesFor(const DeviceConfig& c, int k) {
  Frames f;
  if (c.colorEnabled) {
    const auto s = core::imageSize(c.colorResolution);
    f.color =
        c.colorFormat == ColorFormat::Mjpg ? mjpegFrame(s.width, s.height, k) : rawColorFrame(c, k);
  }
  const auto d = core::imageSize(c.depthMode);
  if (c.depthEnabled || c.irEnabled) {
    f.depth.resize(static_cast<std::size_t>(d.width) * d.height);
    f.ir.resize(f.depth.size());
    for (int y = 0; y < d.height; ++y) {
      for (int x = 0; x < d.width; ++x) {
        f.depth[static_cast<std::size_t>(y) * d.width + x] = depthValue(x, y, k);
        f.ir[static_cast<std::size_t>(y) * d.width + x] = irValue(x, y, k);
      }
    }
  }
  return f;
}

struct WriteOptions {
  int captures = 5;
  int imuPerCapture = 2;
  bool customTrack = true;
  bool calibration = true;
  std::vector<int> skip = {};  // capture indices left out (timestamp gaps)
};

inline std::int64_t captureTimeUs(const DeviceConfig& c, int k) {
  return kStartUs + k * framePeriodUs(c.fps);
}

// A real device calibration (the fixture in tests/data/calibration).
inline const std::string& calibrationJson() {
  static const std::string text = [] {
    std::ifstream in(std::string(NASION_TEST_DATA_DIR) + "/calibration/k4a-device-a.json",
                     std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }();
  return text;
}

inline mkv::RecordingSpec specFor(const DeviceConfig& c, const WriteOptions& o) {
  mkv::RecordingSpec spec;
  spec.config = c;
  spec.device = {"000123412312", "1.6.110", "1.6.79"};
  if (o.calibration) spec.calibrationJson = calibrationJson();
  if (o.customTrack) spec.customTracks.push_back({"TMS_TRIGGER", "S_NASION/TRIGGER", {}});
  return spec;
}

// Writes o.captures captures (and IMU samples, custom blocks) and closes the file.
inline void writeRecording(const std::string& path, const DeviceConfig& c,
                           const WriteOptions& o = {}, bool close = true) {
  auto w = mkv::MkvWriter::create(path, specFor(c, o));
  ASSERT_TRUE(w.ok()) << w.error().message;
  for (int k = 0; k < o.captures; ++k) {
    if (std::find(o.skip.begin(), o.skip.end(), k) != o.skip.end()) continue;
    const Frames f = framesFor(c, k);
    const std::int64_t t = captureTimeUs(c, k);
    Capture cap;
    cap.color = {f.color.data(), f.color.size(), 0, 0, 0, t};
    cap.depth = {reinterpret_cast<const std::uint8_t*>(f.depth.data()),
                 f.depth.size() * 2,
                 0,
                 0,
                 0,
                 t + c.depthDelayOffColorUs};
    cap.ir = cap.depth;
    cap.ir.data = reinterpret_cast<const std::uint8_t*>(f.ir.data());
    const auto s = (*w)->writeCapture(cap);
    ASSERT_TRUE(s.ok()) << s.error().message;
    if (c.imuEnabled) {
      for (int i = 0; i < o.imuPerCapture; ++i) {
        mkv::ImuSample imu;
        imu.accTimestampNs = static_cast<std::uint64_t>(t + 1000 + i * 5000) * 1000;
        imu.gyroTimestampNs = imu.accTimestampNs + 500;
        imu.acc[2] = 9.81f + static_cast<float>(k);
        imu.gyro[0] = 0.01f * static_cast<float>(i);
        ASSERT_TRUE((*w)->writeImu(imu).ok());
      }
    }
    if (o.customTrack && k % 2 == 1) {
      const std::uint8_t edge[3] = {1, static_cast<std::uint8_t>(k), 0xAB};
      ASSERT_TRUE((*w)->writeCustom(0, t + 2000, edge).ok());
    }
  }
  if (close) {
    const auto s = (*w)->close();
    ASSERT_TRUE(s.ok()) << s.error().message;
  } else {
    w->release();  // leak on purpose: simulates a writer that never finished
  }
}

}  // namespace nasion::hal::test
