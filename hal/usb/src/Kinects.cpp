#include "nasion/hal/usb/Kinects.hpp"

#include <libusb-1.0/libusb.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>

namespace nasion::hal::usb {

using core::makeError;

const char* toString(Speed s) noexcept {
  switch (s) {
    case Speed::Unknown:
      return "unknown";
    case Speed::Low:
      return "low speed";
    case Speed::Full:
      return "full speed";
    case Speed::High:
      return "high speed";
    case Speed::Super:
      return "SuperSpeed";
    case Speed::SuperPlus:
      return "SuperSpeed+";
  }
  return "?";
}

std::uint16_t megabits(Speed s) noexcept {
  switch (s) {
    case Speed::Low:
      return 1;
    case Speed::Full:
      return 12;
    case Speed::High:
      return 480;
    case Speed::Super:
      return 5000;
    case Speed::SuperPlus:
      return 10000;
    case Speed::Unknown:
      return 0;
  }
  return 0;
}

std::vector<KinectUnit> pairKinects(const std::vector<UsbDevice>& devices) {
  std::vector<KinectUnit> units;
  std::vector<bool> colorUsed(devices.size(), false);
  for (const UsbDevice& d : devices) {
    if (d.vid != kMicrosoftVid || d.pid != kDepthPid) continue;
    KinectUnit u;
    u.depth = d;
    u.haveDepth = true;
    u.serial = d.serial;
    // The color device of the same unit: same Container ID, else behind the same hub.
    std::size_t best = devices.size();
    for (std::size_t i = 0; i < devices.size(); ++i) {
      const UsbDevice& c = devices[i];
      if (colorUsed[i] || c.vid != kMicrosoftVid || c.pid != kColorPid) continue;
      if (d.haveContainerId && c.haveContainerId) {
        if (c.containerId == d.containerId) {
          best = i;
          u.pairedByContainerId = true;
          break;
        }
        continue;
      }
      if (!d.parent.empty() && c.parent == d.parent) best = i;
    }
    if (best < devices.size()) {
      colorUsed[best] = true;
      u.color = devices[best];
      u.haveColor = true;
    } else {
      u.warnings.push_back("unit " + u.serial + " (depth at port " + d.port +
                           "): no color device found");
    }
    for (const UsbDevice* dev : {&u.depth, &u.color}) {
      if (dev == &u.color && !u.haveColor) continue;
      if (dev->speed != Speed::Unknown && dev->speed < Speed::Super) {
        u.warnings.push_back(std::string(dev == &u.depth ? "depth" : "color") + " device of unit " +
                             u.serial + " at port " + dev->port + " runs at " +
                             toString(dev->speed) + ", not SuperSpeed: use a USB 3 port and cable");
      }
    }
    if (u.serial.empty())
      u.warnings.push_back("depth device at port " + d.port + ": serial number unreadable");
    units.push_back(std::move(u));
  }
  for (std::size_t i = 0; i < devices.size(); ++i) {
    if (devices[i].vid == kMicrosoftVid && devices[i].pid == kColorPid && !colorUsed[i]) {
      KinectUnit u;  // a color device whose depth device is missing
      u.color = devices[i];
      u.haveColor = true;
      u.warnings.push_back("color device at port " + devices[i].port + " without its depth device");
      units.push_back(std::move(u));
    }
  }
  std::stable_sort(units.begin(), units.end(), [](const KinectUnit& a, const KinectUnit& b) {
    return (a.haveDepth ? a.depth.port : a.color.port) <
           (b.haveDepth ? b.depth.port : b.color.port);
  });
  return units;
}

core::Expected<RolesAssigned> assignRoles(const std::vector<KinectUnit>& units,
                                          const std::string& masterSerial,
                                          const std::string& subordinateSerial) {
  if (masterSerial.empty() || subordinateSerial.empty() || masterSerial == subordinateSerial) {
    return makeError("usb: the board/config file must give two different serials (master '" +
                     masterSerial + "', subordinate '" + subordinateSerial + "')");
  }
  RolesAssigned r;
  bool m = false, s = false;
  std::string found;
  for (const KinectUnit& u : units) {
    found +=
        (found.empty() ? "" : ", ") + (u.serial.empty() ? std::string("<no serial>") : u.serial);
    if (u.serial == masterSerial) r.master = u, m = true;
    if (u.serial == subordinateSerial) r.subordinate = u, s = true;
  }
  if (!m || !s) {
    return makeError(std::string("usb: ") +
                     (!m ? "master " + masterSerial : "subordinate " + subordinateSerial) +
                     " is not connected (found: " + (found.empty() ? "none" : found) + ")");
  }
  return r;
}

// ---- libusb ---------------------------------------------------------------------------------

struct KinectMonitor::Impl {
  libusb_context* ctx = nullptr;
  libusb_hotplug_callback_handle handle = 0;
  bool hotplug = false;
  bool dirty = true;
  std::chrono::steady_clock::time_point lastScan{};
  std::map<std::string, KinectUnit> known;  // by depth port (serial may be unreadable)

  ~Impl() {
    if (hotplug) libusb_hotplug_deregister_callback(ctx, handle);
    if (ctx != nullptr) libusb_exit(ctx);
  }

  static std::string readSysfs(const std::string& port, const char* attr) {
    std::ifstream in("/sys/bus/usb/devices/" + port + "/" + attr);
    std::string s;
    std::getline(in, s);
    return s;
  }

  UsbDevice describe(libusb_device* dev) {
    UsbDevice d;
    libusb_device_descriptor desc{};
    libusb_get_device_descriptor(dev, &desc);
    d.vid = desc.idVendor;
    d.pid = desc.idProduct;
    d.bus = libusb_get_bus_number(dev);
    d.address = libusb_get_device_address(dev);
    std::uint8_t ports[8];
    const int n = libusb_get_port_numbers(dev, ports, 8);
    d.port = std::to_string(d.bus) + "-";
    for (int i = 0; i < n; ++i) {
      d.port += (i ? "." : "") + std::to_string(ports[i]);
      if (i == n - 2) d.parent = d.port;
    }
    if (n == 1) d.parent = std::to_string(d.bus) + "-0";  // on a root port: the root hub
    switch (libusb_get_device_speed(dev)) {
      case LIBUSB_SPEED_LOW:
        d.speed = Speed::Low;
        break;
      case LIBUSB_SPEED_FULL:
        d.speed = Speed::Full;
        break;
      case LIBUSB_SPEED_HIGH:
        d.speed = Speed::High;
        break;
      case LIBUSB_SPEED_SUPER:
        d.speed = Speed::Super;
        break;
      case LIBUSB_SPEED_SUPER_PLUS:
        d.speed = Speed::SuperPlus;
        break;
      default:
        d.speed = Speed::Unknown;
        break;
    }
    d.serial = readSysfs(d.port, "serial");
    // BOS Container ID needs the device open; permissions or a mocked device may refuse it. Do
    // not try without a device node: libusb then takes the device for unplugged and drops it.
    char node[40];
    std::snprintf(node, sizeof node, "/dev/bus/usb/%03u/%03u", d.bus, d.address);
    libusb_device_handle* h = nullptr;
    if (::access(node, F_OK) == 0 && libusb_open(dev, &h) == 0) {
      libusb_bos_descriptor* bos = nullptr;
      if (libusb_get_bos_descriptor(h, &bos) == 0) {
        for (std::uint8_t i = 0; i < bos->bNumDeviceCaps; ++i) {
          if (bos->dev_capability[i]->bDevCapabilityType != LIBUSB_BT_CONTAINER_ID) continue;
          libusb_container_id_descriptor* cid = nullptr;
          if (libusb_get_container_id_descriptor(ctx, bos->dev_capability[i], &cid) == 0) {
            std::copy(cid->ContainerID, cid->ContainerID + 16, d.containerId.begin());
            d.haveContainerId = true;
            libusb_free_container_id_descriptor(cid);
          }
        }
        libusb_free_bos_descriptor(bos);
      }
      if (d.serial.empty() && desc.iSerialNumber != 0) {
        unsigned char buf[64] = {};
        if (libusb_get_string_descriptor_ascii(h, desc.iSerialNumber, buf, sizeof buf) > 0) {
          d.serial = reinterpret_cast<const char*>(buf);
        }
      }
      libusb_close(h);
    }
    return d;
  }

  std::vector<KinectUnit> scan() {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx, &list);
    std::vector<UsbDevice> devices;
    for (ssize_t i = 0; i < n; ++i) {
      libusb_device_descriptor desc{};
      if (libusb_get_device_descriptor(list[i], &desc) != 0 || desc.idVendor != kMicrosoftVid)
        continue;
      if (desc.idProduct != kDepthPid && desc.idProduct != kColorPid) continue;
      devices.push_back(describe(list[i]));
    }
    if (n >= 0) libusb_free_device_list(list, 1);
    lastScan = std::chrono::steady_clock::now();
    dirty = false;
    return pairKinects(devices);
  }
};

namespace {
int onHotplug(libusb_context*, libusb_device*, libusb_hotplug_event, void* user) {
  static_cast<KinectMonitor::Impl*>(user)->dirty = true;
  return 0;  // stay registered
}
}  // namespace

KinectMonitor::KinectMonitor(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
KinectMonitor::~KinectMonitor() = default;

core::Expected<std::unique_ptr<KinectMonitor>> KinectMonitor::create() {
  auto impl = std::make_unique<Impl>();
  const int rc = libusb_init(&impl->ctx);
  if (rc != 0) return makeError(std::string("usb: libusb_init: ") + libusb_error_name(rc));
  if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) != 0) {
    impl->hotplug =
        libusb_hotplug_register_callback(
            impl->ctx,
            static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                              LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
            static_cast<libusb_hotplug_flag>(0), kMicrosoftVid, LIBUSB_HOTPLUG_MATCH_ANY,
            LIBUSB_HOTPLUG_MATCH_ANY, onHotplug, impl.get(), &impl->handle) == LIBUSB_SUCCESS;
  }
  return std::unique_ptr<KinectMonitor>(new KinectMonitor(std::move(impl)));
}

bool KinectMonitor::hotplugSupported() const noexcept {
  return m_impl->hotplug;
}

std::vector<KinectUnit> KinectMonitor::scan() {
  return m_impl->scan();
}

std::vector<UnitChange> KinectMonitor::poll(int timeoutMs, int periodMs) {
  Impl& m = *m_impl;
  if (m.hotplug) {
    timeval tv{timeoutMs / 1000, static_cast<suseconds_t>(timeoutMs % 1000) * 1000};
    libusb_handle_events_timeout_completed(m.ctx, &tv, nullptr);
  }
  const bool periodic = !m.hotplug && std::chrono::steady_clock::now() - m.lastScan >=
                                          std::chrono::milliseconds(periodMs);
  std::vector<UnitChange> changes;
  if (!m.dirty && !periodic) return changes;
  std::map<std::string, KinectUnit> now;
  for (KinectUnit& u : m.scan()) {
    const std::string key = u.haveDepth ? u.depth.port : u.color.port;
    now.emplace(key, std::move(u));
  }
  for (const auto& [key, u] : m.known) {
    if (!now.count(key)) changes.push_back({UnitChange::Kind::Removed, u});
  }
  for (const auto& [key, u] : now) {
    if (!m.known.count(key)) changes.push_back({UnitChange::Kind::Added, u});
  }
  m.known = std::move(now);
  return changes;
}

}  // namespace nasion::hal::usb
