// The usb thread: follows the Kinects on USB (hal::usb::KinectMonitor: libusb hotplug, or a
// periodic enumeration) and keeps whether each role's device is connected at SuperSpeed, for
// DeviceStatus and the operator. Started for live devices only: a replay has no USB devices.
// Hotplug events allocate (libusb's enumeration); they are rare and off the tracking path.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/usb/Kinects.hpp"

namespace nasion::firmware {

struct UsbLink {
  bool connected = false;
  bool superSpeed = false;
};

class UsbMonitorStage {
 public:
  // The serials of the master and the subordinate (empty: the first and second unit seen).
  UsbMonitorStage(std::string masterSerial, std::string subordinateSerial)
      : m_serials{std::move(masterSerial), std::move(subordinateSerial)} {}

  // Until stop: waits for changes on the monitor, at most pollMs at a time.
  void run(hal::usb::KinectMonitor& monitor, const std::atomic<bool>& stop, int pollMs = 100);
  // Takes a scan (at start) or the changes since the last one.
  void apply(const std::vector<hal::usb::KinectUnit>& scan);
  void apply(const std::vector<hal::usb::UnitChange>& changes);

  // role 0: master, 1: subordinate. From any thread.
  UsbLink link(int role) const noexcept;
  std::uint64_t changes() const noexcept { return m_changes.load(); }
  Heartbeat& heartbeat() noexcept { return m_heartbeat; }

 private:
  int roleOf(const std::string& serial);
  std::string m_serials[2];
  std::atomic<bool> m_connected[2] = {false, false}, m_superSpeed[2] = {false, false};
  std::atomic<std::uint64_t> m_changes{0};
  Heartbeat m_heartbeat;
};

}  // namespace nasion::firmware
