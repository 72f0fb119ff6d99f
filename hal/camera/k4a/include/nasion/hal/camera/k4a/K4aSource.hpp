// The live backend: one Azure Kinect through the Azure Kinect Sensor SDK (libk4a), which is
// loaded at run time (dlopen: the SDK's soname, or NASION_K4A_LIBRARY). Compiled against the
// SDK's public headers; see README "Live cameras".
#pragma once

#include <atomic>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal {

struct K4aSourceOptions {
  std::string serial;  // the device to open; empty: the first one
  DeviceConfig config;
  std::size_t poolDepth = 4;
  int captureTimeoutMs = 200;  // next() gives NotReady after this long without a capture
  int reopenIntervalMs = 50;   // a lost device: how often next() looks for it again
};

// The Azure Kinects libk4a sees now (`nasion devices`): each opened in turn, read and closed.
core::Expected<std::vector<AttachedDevice>> listK4aDevices();

class K4aSource final : public CaptureSource {
 public:
  // Opens the device by serial and starts its cameras in options.config's modes and sync role.
  // Of a wired sync pair, open the subordinate first (the SDK's rule: the master's first pulse
  // must find the subordinate started).
  //
  // Hotplug: a read that fails (K4A_WAIT_RESULT_FAILED: unplugged, or the device's USB link
  // reset) closes the device and returns NotReady; health() says it is not connected. From then
  // on each next() looks for the serial again (every reopenIntervalMs, sleeping in between) and,
  // when libk4a lists it, opens and restarts it in the same modes and role. A subordinate that
  // stays started while its master is away simply waits for the master's pulses again; a
  // master that comes back restarts the pulses, so neither restart needs the other. A reopen
  // reads the sync jacks again (health().syncJacks; info() keeps those of the first open).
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
  SourceHealth health() const noexcept override;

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
  std::int64_t m_nextReopenNs = 0;
  std::atomic<bool> m_connected{true};
  std::atomic<std::uint64_t> m_losses{0}, m_reopens{0}, m_timeouts{0};
  std::atomic<std::int64_t> m_lostAtNs{0}, m_reopenedAtNs{0};
  std::atomic<float> m_temperatureC{NAN};
  // The sync jacks read at open and at each reopen (info() keeps those of the open: it is read
  // from other threads without a lock).
  std::atomic<bool> m_syncIn{false}, m_syncOut{false};

  ReadStatus lost(const char* why) noexcept;
  ReadStatus reopen() noexcept;

 public:
  bool syncInConnected() const noexcept { return m_syncIn.load(); }
  bool syncOutConnected() const noexcept { return m_syncOut.load(); }
};

}  // namespace nasion::hal
