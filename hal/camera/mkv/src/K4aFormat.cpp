#include "nasion/hal/camera/mkv/K4aFormat.hpp"

#include <cstring>

namespace nasion::hal::mkv {

namespace {
void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
void putFloat(std::uint8_t* p, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  put32(p, u);
}
float getFloat(const std::uint8_t* p) {
  const std::uint32_t u = get32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
}  // namespace

std::array<std::uint8_t, kBitmapInfoHeaderSize> encode(const BitmapInfoHeader& h) noexcept {
  std::array<std::uint8_t, kBitmapInfoHeaderSize> b{};
  put32(&b[0], kBitmapInfoHeaderSize);  // biSize
  put32(&b[4], h.width);
  put32(&b[8], h.height);
  put16(&b[12], 1);  // biPlanes
  put16(&b[14], h.bitCount);
  put32(&b[16], h.compression);
  put32(&b[20], h.sizeImage);
  return b;  // XPelsPerMeter, YPelsPerMeter, ClrUsed, ClrImportant: 0
}

std::optional<BitmapInfoHeader> decodeBitmapInfoHeader(const std::uint8_t* d,
                                                       std::size_t size) noexcept {
  if (d == nullptr || size != kBitmapInfoHeaderSize || get32(d) != kBitmapInfoHeaderSize) {
    return std::nullopt;
  }
  return BitmapInfoHeader{get32(d + 4), get32(d + 8), get16(d + 14), get32(d + 16), get32(d + 20)};
}

std::uint32_t fourccOf(ColorFormat f) noexcept {
  switch (f) {
    case ColorFormat::Mjpg:
      return kFourccMjpg;
    case ColorFormat::Nv12:
      return kFourccNv12;
    case ColorFormat::Yuy2:
      return kFourccYuy2;
    case ColorFormat::Bgra:
      return kFourccBgra;
  }
  return 0;
}

std::optional<ColorFormat> colorFormatFromFourcc(std::uint32_t f) noexcept {
  if (f == kFourccMjpg) return ColorFormat::Mjpg;
  if (f == kFourccNv12) return ColorFormat::Nv12;
  if (f == kFourccYuy2) return ColorFormat::Yuy2;
  if (f == kFourccBgra) return ColorFormat::Bgra;
  return std::nullopt;
}

BitmapInfoHeader colorBitmapInfo(const DeviceConfig& c) noexcept {
  const auto s = core::imageSize(c.colorResolution);
  BitmapInfoHeader h;
  h.width = static_cast<std::uint32_t>(s.width);
  h.height = static_cast<std::uint32_t>(s.height);
  h.compression = fourccOf(c.colorFormat);
  h.sizeImage = static_cast<std::uint32_t>(rawColorBytes(c));
  switch (c.colorFormat) {
    case ColorFormat::Mjpg:
      h.bitCount = 24;
      break;
    case ColorFormat::Nv12:
      h.bitCount = 12;
      break;
    case ColorFormat::Yuy2:
      h.bitCount = 16;
      break;
    case ColorFormat::Bgra:
      h.bitCount = 32;
      break;
  }
  return h;
}

BitmapInfoHeader depthBitmapInfo(const DeviceConfig& c) noexcept {
  const auto s = core::imageSize(c.depthMode);
  return {static_cast<std::uint32_t>(s.width), static_cast<std::uint32_t>(s.height), 16,
          kFourccB16g, static_cast<std::uint32_t>(depthBytes(c))};
}

std::string_view colorModeString(const DeviceConfig& c) {
  // "<FMT>_<height>P", as record.cpp writes it.
  static constexpr std::string_view kNames[4][6] = {
      {"MJPG_720P", "MJPG_1080P", "MJPG_1440P", "MJPG_1536P", "MJPG_2160P", "MJPG_3072P"},
      {"NV12_720P", "NV12_1080P", "NV12_1440P", "NV12_1536P", "NV12_2160P", "NV12_3072P"},
      {"YUY2_720P", "YUY2_1080P", "YUY2_1440P", "YUY2_1536P", "YUY2_2160P", "YUY2_3072P"},
      {"BGRA_720P", "BGRA_1080P", "BGRA_1440P", "BGRA_1536P", "BGRA_2160P", "BGRA_3072P"}};
  return kNames[static_cast<int>(c.colorFormat)][static_cast<int>(c.colorResolution)];
}

std::optional<DepthMode> depthModeFromString(std::string_view s) noexcept {
  for (DepthMode m : core::kAllDepthModes) {
    if (s == core::toString(m)) return m;
  }
  if (s == "NFOV_2x2BINNED") return DepthMode::Nfov2x2Binned;  // legacy spelling, as the SDK
  if (s == "WFOV_2x2BINNED") return DepthMode::Wfov2x2Binned;
  return std::nullopt;
}

std::optional<WiredSyncMode> syncModeFromString(std::string_view s) noexcept {
  for (WiredSyncMode m :
       {WiredSyncMode::Standalone, WiredSyncMode::Master, WiredSyncMode::Subordinate}) {
    if (s == toString(m)) return m;
  }
  return std::nullopt;
}

std::optional<ColorResolution> colorResolutionFromSize(int width, int height) noexcept {
  for (ColorResolution r : core::kAllColorResolutions) {
    const auto s = core::imageSize(r);
    if (s.width == width && s.height == height) return r;
  }
  return std::nullopt;
}

std::array<std::uint8_t, kImuSampleSize> encode(const ImuSample& s) noexcept {
  std::array<std::uint8_t, kImuSampleSize> b{};
  put64(&b[0], s.accTimestampNs);
  for (int i = 0; i < 3; ++i) putFloat(&b[8 + 4 * i], s.acc[i]);
  put64(&b[20], s.gyroTimestampNs);
  for (int i = 0; i < 3; ++i) putFloat(&b[28 + 4 * i], s.gyro[i]);
  return b;
}

ImuSample decodeImuSample(const std::uint8_t* d) noexcept {
  ImuSample s;
  s.accTimestampNs = get64(d);
  for (std::size_t i = 0; i < 3; ++i) s.acc[i] = getFloat(d + 8 + 4 * i);
  s.gyroTimestampNs = get64(d + 20);
  for (std::size_t i = 0; i < 3; ++i) s.gyro[i] = getFloat(d + 28 + 4 * i);
  return s;
}

}  // namespace nasion::hal::mkv
