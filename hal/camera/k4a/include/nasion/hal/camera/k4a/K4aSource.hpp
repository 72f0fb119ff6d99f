// The live backend: one Azure Kinect through the Azure Kinect Sensor SDK (libk4a), which is
// loaded at run time (dlopen: the SDK's soname, or NASION_K4A_LIBRARY). Compiled against the
// SDK's public headers; see README "Live cameras".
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
  // Opens the device by serial and starts its cameras in options.config's modes and sync role.
  // Of a wired sync pair, open the subordinate first (the SDK's rule: the master's first pulse
  // must find the subordinate started).
  static core::Expected<std::unique_ptr<K4aSource>> open(const K4aSourceOptions& options);
  // Whether libk4a loads and has every function this backend calls; the error says why not.
  static core::Status libraryStatus();
  // Whether the library at `path` (a file or a soname) has every function; it stays loaded.
  static core::Status probeLibrary(const std::string& path);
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
  bool m_syncIn = false, m_syncOut = false;  // the sync jacks' cables, at open

 public:
  bool syncInConnected() const noexcept { return m_syncIn; }
  bool syncOutConnected() const noexcept { return m_syncOut; }
};

}  // namespace nasion::hal
