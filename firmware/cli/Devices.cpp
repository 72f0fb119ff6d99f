// nasion devices [--json]: the Azure Kinects attached, for the technician filling in the
// configuration's serials: the units on USB (hal/usb: depth and color device, link speed) and,
// through libk4a (the loader the appliance uses), each device's serial, firmware versions and
// sync jacks, with the role its cabling suggests. JSON keys are stable (firmware/cli/README.md).
#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "Commands.hpp"
#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/hal/usb/Kinects.hpp"

namespace nasion::cli {

namespace {

using nlohmann::json;

// The role a device's cables say: Sync Out cabled (and Sync In free) is the master of a wired
// pair; Sync In cabled, a subordinate; neither, standalone.
const char* suggestedRole(const hal::SyncJacks& j) {
  if (!j.known) return "unknown";
  if (j.out && !j.in) return "master";
  if (j.in) return "subordinate";
  return "standalone";
}

json usbJson(const hal::usb::KinectUnit& u) {
  json w = json::array();
  for (const std::string& s : u.warnings) w.push_back(s);
  return {{"serial", u.serial},
          {"depth_port", u.haveDepth ? u.depth.port : ""},
          {"color_port", u.haveColor ? u.color.port : ""},
          {"depth_speed", u.haveDepth ? hal::usb::toString(u.depth.speed) : "absent"},
          {"color_speed", u.haveColor ? hal::usb::toString(u.color.speed) : "absent"},
          {"super_speed", u.superSpeed()},
          {"warnings", w}};
}

json k4aJson(const hal::AttachedDevice& d) {
  return {{"index", d.index},
          {"openable", d.openable},
          {"serial", d.device.serial},
          {"color_firmware", d.device.colorFirmware},
          {"depth_firmware", d.device.depthFirmware},
          {"sync_in_cable", d.syncJacks.in},
          {"sync_out_cable", d.syncJacks.out},
          {"suggested_role", d.openable ? suggestedRole(d.syncJacks) : "unknown"}};
}

void printText(const json& j) {
  const json& usb = j["usb"];
  if (usb.contains("error")) {
    std::printf("USB: not enumerated: %s\n", usb["error"].get<std::string>().c_str());
  } else if (usb["units"].empty()) {
    std::printf("USB: no Azure Kinect attached\n");
  }
  for (const json& u : usb.value("units", json::array())) {
    std::printf(
        "USB: %s  depth %s (%s), color %s (%s)%s\n", u["serial"].get<std::string>().c_str(),
        u["depth_port"].get<std::string>().c_str(), u["depth_speed"].get<std::string>().c_str(),
        u["color_port"].get<std::string>().c_str(), u["color_speed"].get<std::string>().c_str(),
        u["super_speed"].get<bool>() ? "" : "  NOT SuperSpeed");
    for (const json& w : u["warnings"]) std::printf("     %s\n", w.get<std::string>().c_str());
  }
  const json& k = j["k4a"];
  if (!k["available"].get<bool>()) {
    std::printf("libk4a: not available (%s): no serial, firmware or sync jack facts\n",
                k["error"].get<std::string>().c_str());
    return;
  }
  if (k["devices"].empty()) std::printf("libk4a: no Azure Kinect attached\n");
  std::string master, subordinate;
  for (const json& d : k["devices"]) {
    if (!d["openable"].get<bool>()) {
      std::printf("libk4a: device %u: cannot be opened (in use by another process?)\n",
                  d["index"].get<unsigned>());
      continue;
    }
    const std::string serial = d["serial"].get<std::string>();
    const std::string role = d["suggested_role"].get<std::string>();
    std::printf(
        "libk4a: device %u: serial %s, firmware color %s depth %s, sync in %s, sync out %s"
        " -> %s\n",
        d["index"].get<unsigned>(), serial.c_str(), d["color_firmware"].get<std::string>().c_str(),
        d["depth_firmware"].get<std::string>().c_str(),
        d["sync_in_cable"].get<bool>() ? "cabled" : "free",
        d["sync_out_cable"].get<bool>() ? "cabled" : "free", role.c_str());
    if (role == "master" && master.empty()) master = serial;
    if (role == "subordinate" && subordinate.empty()) subordinate = serial;
  }
  if (!master.empty() || !subordinate.empty()) {
    std::printf(
        "\nfor the configuration (source:):\n  master_serial: \"%s\"\n"
        "  subordinate_serial: \"%s\"\n",
        master.c_str(), subordinate.c_str());
  }
}

int listDevices(bool asJson) {
  json j;
  auto monitor = hal::usb::KinectMonitor::create();
  if (monitor.ok()) {
    json units = json::array();
    for (const hal::usb::KinectUnit& u : (*monitor)->scan()) units.push_back(usbJson(u));
    j["usb"] = {{"units", units}};
  } else {
    j["usb"] = {{"error", monitor.error().message}};
  }
  auto k4a = hal::listLiveDevices();
  if (k4a.ok()) {
    json devices = json::array();
    for (const hal::AttachedDevice& d : *k4a) devices.push_back(k4aJson(d));
    j["k4a"] = {{"available", true}, {"devices", devices}};
  } else {
    j["k4a"] = {{"available", false}, {"error", k4a.error().message}, {"devices", json::array()}};
  }
  if (asJson) {
    std::printf("%s\n", j.dump().c_str());
  } else {
    printText(j);
  }
  return k4a.ok() ? 0 : 2;
}

}  // namespace

Run addDevices(CLI::App& cmd) {
  auto asJson = std::make_shared<bool>(false);
  cmd.footer(
      "Lists the Azure Kinects attached: the units on USB (depth and color device, link speed),\n"
      "and through libk4a (the SDK's libk4a.so.1.4, or NASION_K4A_LIBRARY=PATH, as `nasion run`\n"
      "loads it) each device's serial, firmware versions and sync jacks, with the role its\n"
      "cables suggest (Sync Out cabled: master; Sync In cabled: subordinate) and the two\n"
      "configuration lines to copy. No device attached is not an error.\n"
      "Exit: 0 listed (possibly none), 2 libk4a not available (the USB units are still listed).");
  cmd.add_flag("--json", *asJson, "one JSON object: usb.units[], k4a.available, k4a.devices[]");
  return [asJson] { return listDevices(*asJson); };
}

}  // namespace nasion::cli
