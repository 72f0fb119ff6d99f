#include "nasion/hal/camera/Camera.hpp"

#include "nasion/hal/camera/CaptureSource.hpp"

namespace nasion::hal {

std::size_t maxColorBytes(const DeviceConfig& c) noexcept {
  const auto s = core::imageSize(c.colorResolution);
  return static_cast<std::size_t>(s.width) * static_cast<std::size_t>(s.height) * 4;
}

std::size_t depthBytes(const DeviceConfig& c) noexcept {
  const auto s = core::imageSize(c.depthMode);
  return static_cast<std::size_t>(s.width) * static_cast<std::size_t>(s.height) * 2;
}

int colorStrideBytes(const DeviceConfig& c) noexcept {
  const int w = core::imageSize(c.colorResolution).width;
  switch (c.colorFormat) {
    case ColorFormat::Mjpg:
      return 0;
    case ColorFormat::Nv12:
      return w;
    case ColorFormat::Yuy2:
      return 2 * w;
    case ColorFormat::Bgra:
      return 4 * w;
  }
  return 0;
}

std::size_t rawColorBytes(const DeviceConfig& c) noexcept {
  const auto s = core::imageSize(c.colorResolution);
  const auto px = static_cast<std::size_t>(s.width) * static_cast<std::size_t>(s.height);
  switch (c.colorFormat) {
    case ColorFormat::Mjpg:
      return 0;
    case ColorFormat::Nv12:
      return px * 3 / 2;
    case ColorFormat::Yuy2:
      return px * 2;
    case ColorFormat::Bgra:
      return px * 4;
  }
  return 0;
}

const char* toString(ColorFormat f) noexcept {
  switch (f) {
    case ColorFormat::Mjpg:
      return "MJPG";
    case ColorFormat::Nv12:
      return "NV12";
    case ColorFormat::Yuy2:
      return "YUY2";
    case ColorFormat::Bgra:
      return "BGRA";
  }
  return "?";
}

const char* toString(WiredSyncMode m) noexcept {
  switch (m) {
    case WiredSyncMode::Standalone:
      return "STANDALONE";
    case WiredSyncMode::Master:
      return "MASTER";
    case WiredSyncMode::Subordinate:
      return "SUBORDINATE";
  }
  return "?";
}

const char* toString(ReadStatus s) noexcept {
  switch (s) {
    case ReadStatus::Ok:
      return "ok";
    case ReadStatus::EndOfStream:
      return "end of stream";
    case ReadStatus::PoolExhausted:
      return "pool exhausted";
    case ReadStatus::Corrupt:
      return "corrupt data skipped";
    case ReadStatus::NotReady:
      return "not ready";
    case ReadStatus::Failed:
      return "failed";
  }
  return "?";
}

}  // namespace nasion::hal
