// The live backend: one Azure Kinect through the Azure Kinect Sensor SDK (libk4a). Built only
// when the SDK is found (it is not in Debian); see README "Live cameras".
#pragma once

#include <memory>
#include <string>

#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal {

struct K4aSourceOptions {
  std::string serial;  // the device to open; empty: the first one
  DeviceConfig config;
  std::size_t poolDepth = 4;
  int captureTimeoutMs = 200;  // next() gives Failed after this long without a capture
};

class K4aSource final : public CaptureSource {
 public:
  static core::Expected<std::unique_ptr<K4aSource>> open(const K4aSourceOptions& options);
  ~K4aSource() override;

  const SourceInfo& info() const noexcept override { return m_info; }
  ReadStatus next(PooledCapture& out) noexcept override;
  std::size_t drainEvents(std::span<DataEvent> out) noexcept override;
  SourceCounters counters() const noexcept override { return m_counters; }
  std::string lastError() const override { return m_error; }

  struct Device;

 private:
  K4aSource() = default;
  std::unique_ptr<Device> m_device;
  std::unique_ptr<FramePool> m_pool;
  K4aSourceOptions m_options;
  SourceInfo m_info;
  SourceCounters m_counters;
  std::uint64_t m_sequence = 0;
  std::int64_t m_lastUs = 0;
  bool m_haveLast = false;
  std::string m_error;
};

}  // namespace nasion::hal
