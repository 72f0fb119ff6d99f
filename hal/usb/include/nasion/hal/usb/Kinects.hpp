// Finds Azure Kinect DK units on USB (libusb-1.0) and follows them being plugged and unplugged.
//
// A unit shows up as several USB devices behind its own internal hub (VID 0x045E): the depth
// device (PID 0x097C, which carries the unit's serial number) and the color device (0x097D).
// They are paired by the BOS Container ID that both report (the USB 3 way of saying "same
// physical unit"); when a device cannot be opened to read its BOS (permissions, a mocked device),
// by topology: devices behind the same internal hub. Both must run at SuperSpeed; a unit that
// enumerated at high speed only is reported with its port. Roles come from the serials in the
// board or config file.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal::usb {

inline constexpr std::uint16_t kMicrosoftVid = 0x045E;
inline constexpr std::uint16_t kDepthPid = 0x097C;
inline constexpr std::uint16_t kColorPid = 0x097D;

enum class Speed : std::uint8_t { Unknown, Low, Full, High, Super, SuperPlus };
const char* toString(Speed s) noexcept;
std::uint16_t megabits(Speed s) noexcept;  // 5000 for Super, 480 for High, ...

struct UsbDevice {
  std::uint16_t vid = 0, pid = 0;
  std::uint8_t bus = 0, address = 0;
  std::string port;    // sysfs name, e.g. "2-1.2"
  std::string parent;  // the hub's port, e.g. "2-1"
  Speed speed = Speed::Unknown;
  std::string serial;  // empty if unknown
  bool haveContainerId = false;
  std::array<std::uint8_t, 16> containerId{};
};

struct KinectUnit {
  std::string serial;
  UsbDevice depth;
  UsbDevice color;
  bool haveDepth = false, haveColor = false;
  bool pairedByContainerId = false;
  bool superSpeed() const noexcept {
    return haveDepth && haveColor && depth.speed >= Speed::Super && color.speed >= Speed::Super;
  }
  std::vector<std::string> warnings;  // e.g. "color device at port 2-1.2 is high speed only"
};

// Pairs the devices of a listing into units. Pure; the order of units follows the depth devices.
std::vector<KinectUnit> pairKinects(const std::vector<UsbDevice>& devices);

struct RolesAssigned {
  KinectUnit master;
  KinectUnit subordinate;
};
// Errors name the serial that is missing, or the unit no role was given to.
core::Expected<RolesAssigned> assignRoles(const std::vector<KinectUnit>& units,
                                          const std::string& masterSerial,
                                          const std::string& subordinateSerial);

struct UnitChange {
  enum class Kind : std::uint8_t { Added, Removed } kind = Kind::Added;
  KinectUnit unit;
};

class KinectMonitor {
 public:
  static core::Expected<std::unique_ptr<KinectMonitor>> create();
  ~KinectMonitor();
  KinectMonitor(const KinectMonitor&) = delete;
  KinectMonitor& operator=(const KinectMonitor&) = delete;

  // Enumerates now.
  std::vector<KinectUnit> scan();
  // Waits up to timeoutMs for hotplug events (libusb hotplug where udev exists; otherwise a
  // periodic enumeration every periodMs), rescans when something changed, and returns the units
  // that appeared or disappeared since the last call.
  std::vector<UnitChange> poll(int timeoutMs, int periodMs = 1000);
  bool hotplugSupported() const noexcept;

  struct Impl;

 private:
  explicit KinectMonitor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

}  // namespace nasion::hal::usb
