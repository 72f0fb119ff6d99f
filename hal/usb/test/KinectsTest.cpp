// Kinect discovery against real libusb, with two Azure Kinects described to it by umockdev
// (this test runs under umockdev-wrapper): enumeration, pairing, speed check, roles, and
// unplugging and replugging one unit. Plus the pairing logic on hand-made listings.
#include "nasion/hal/usb/Kinects.hpp"

#include <gtest/gtest.h>
#include <umockdev.h>

#include <cstdlib>
#include <string>
#include <vector>

namespace nasion::hal::usb {
namespace {

struct MockUnit {
  std::string hub, depth, color;
};

// Adds one Kinect: its internal hub on `port` with the depth device on .1 and the color device
// on .2, as the real unit enumerates.
class Testbed {
 public:
  Testbed() : m_tb(umockdev_testbed_new()) {}
  ~Testbed() { g_object_unref(m_tb); }

  MockUnit addKinect(int bus, int port, const char* serial, const char* colorSpeed = "5000") {
    const std::string hubPort = std::to_string(bus) + "-" + std::to_string(port);
    MockUnit u;
    u.hub = add(hubPort, nullptr, "097a", "5000", nullptr);
    u.depth = add(hubPort + ".1", u.hub.c_str(), "097c", "5000", serial);
    u.color = add(hubPort + ".2", u.hub.c_str(), "097d", colorSpeed, nullptr);
    return u;
  }

  void unplug(const MockUnit& u) {
    for (const std::string* d : {&u.color, &u.depth, &u.hub})
      umockdev_testbed_uevent(m_tb, d->c_str(), "remove");
    for (const std::string* d : {&u.color, &u.depth, &u.hub})
      umockdev_testbed_remove_device(m_tb, d->c_str());
  }

  void announce(const MockUnit& u) {
    for (const std::string* d : {&u.hub, &u.depth, &u.color})
      umockdev_testbed_uevent(m_tb, d->c_str(), "add");
  }

 private:
  std::string add(const std::string& port, const char* parent, const char* pid, const char* speed,
                  const char* serial) {
    const int bus = std::stoi(port.substr(0, port.find('-')));
    const int devnum = ++m_devnum;
    char busnum[16], dev[16], node[64], majmin[32];
    std::snprintf(busnum, sizeof busnum, "%d", bus);
    std::snprintf(dev, sizeof dev, "%d", devnum);
    std::snprintf(node, sizeof node, "/dev/bus/usb/%03d/%03d", bus, devnum);
    std::snprintf(majmin, sizeof majmin, "189:%d", (bus - 1) * 128 + devnum - 1);
    char busnum3[16], dev3[16];  // udev's BUSNUM/DEVNUM properties, as the kernel sets them
    std::snprintf(busnum3, sizeof busnum3, "%03d", bus);
    std::snprintf(dev3, sizeof dev3, "%03d", devnum);
    gchar* path = umockdev_testbed_add_device(
        m_tb, "usb", port.c_str(), parent, "idVendor", "045e", "idProduct", pid, "busnum", busnum,
        "devnum", dev, "speed", speed, "dev", majmin, "serial", serial != nullptr ? serial : "",
        nullptr, "DEVTYPE", "usb_device", "DEVNAME", node, "BUSNUM", busnum3, "DEVNUM", dev3,
        nullptr);
    // Device descriptor (USB 3.2, VID 045E, the PID) and a minimal configuration descriptor.
    const unsigned pidValue = static_cast<unsigned>(std::stoul(pid, nullptr, 16));
    unsigned char desc[27] = {18,
                              1,
                              0x20,
                              0x03,
                              0xEF,
                              0x02,
                              0x01,
                              9,
                              0x5E,
                              0x04,
                              static_cast<unsigned char>(pidValue & 0xFF),
                              static_cast<unsigned char>(pidValue >> 8),
                              0x00,
                              0x01,
                              1,
                              2,
                              3,
                              1,
                              9,
                              2,
                              9,
                              0,
                              0,
                              1,
                              0,
                              0x80,
                              50};
    umockdev_testbed_set_attribute_binary(m_tb, path, "descriptors", desc, sizeof desc);
    std::string s(path);
    g_free(path);
    return s;
  }

  UMockdevTestbed* m_tb;
  int m_devnum = 1;
};

TEST(Kinects, DiscoversAndPairsTwoUnitsAndAssignsRoles) {
  ASSERT_NE(std::getenv("LD_PRELOAD"), nullptr) << "run this test under umockdev-wrapper";
  Testbed tb;
  tb.addKinect(2, 1, "000123412312");
  tb.addKinect(2, 2, "000456712712");
  auto mon = KinectMonitor::create();
  ASSERT_TRUE(mon.ok()) << mon.error().message;
  const auto units = (*mon)->scan();
  ASSERT_EQ(units.size(), 2u);
  for (const KinectUnit& u : units) {
    EXPECT_TRUE(u.haveDepth && u.haveColor) << u.serial;
    EXPECT_EQ(u.depth.parent, u.color.parent);  // behind the same internal hub
    EXPECT_TRUE(u.superSpeed());
    EXPECT_TRUE(u.warnings.empty()) << u.warnings.front();
  }
  EXPECT_EQ(units[0].serial, "000123412312");
  EXPECT_EQ(units[0].depth.port, "2-1.1");
  EXPECT_EQ(units[0].color.port, "2-1.2");
  const auto roles = assignRoles(units, "000456712712", "000123412312");
  ASSERT_TRUE(roles.ok()) << roles.error().message;
  EXPECT_EQ(roles->master.depth.port, "2-2.1");
  EXPECT_EQ(roles->subordinate.depth.port, "2-1.1");
  const auto missing = assignRoles(units, "000999999999", "000123412312");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("master 000999999999 is not connected"), std::string::npos)
      << missing.error().message;
}

TEST(Kinects, AHighSpeedOnlyDeviceIsNamedWithItsPort) {
  ASSERT_NE(std::getenv("LD_PRELOAD"), nullptr) << "run this test under umockdev-wrapper";
  Testbed tb;
  tb.addKinect(3, 4, "000123412312", "480");
  auto mon = KinectMonitor::create();
  ASSERT_TRUE(mon.ok());
  const auto units = (*mon)->scan();
  ASSERT_EQ(units.size(), 1u);
  EXPECT_FALSE(units[0].superSpeed());
  ASSERT_EQ(units[0].warnings.size(), 1u);
  EXPECT_NE(units[0].warnings[0].find(
                "color device of unit 000123412312 at port 3-4.2 runs at high speed"),
            std::string::npos)
      << units[0].warnings[0];
}

TEST(Kinects, FollowsUnplugAndReplug) {
  ASSERT_NE(std::getenv("LD_PRELOAD"), nullptr) << "run this test under umockdev-wrapper";
  Testbed tb;
  const MockUnit a = tb.addKinect(2, 1, "000123412312");
  tb.addKinect(2, 2, "000456712712");
  auto mon = KinectMonitor::create();
  ASSERT_TRUE(mon.ok());
  auto changes = (*mon)->poll(0, 100);
  ASSERT_EQ(changes.size(), 2u);
  EXPECT_EQ(changes[0].kind, UnitChange::Kind::Added);

  tb.unplug(a);
  std::vector<UnitChange> seen;
  for (int i = 0; i < 40 && seen.empty(); ++i) seen = (*mon)->poll(50, 100);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, UnitChange::Kind::Removed);
  EXPECT_EQ(seen[0].unit.serial, "000123412312");
  EXPECT_EQ((*mon)->scan().size(), 1u);

  const MockUnit again = tb.addKinect(2, 1, "000123412312");
  tb.announce(again);
  seen.clear();
  for (int i = 0; i < 40 && seen.empty(); ++i) seen = (*mon)->poll(50, 100);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, UnitChange::Kind::Added);
  EXPECT_EQ(seen[0].unit.serial, "000123412312");
}

TEST(PairKinects, ContainerIdBeatsTopologyAndLeftoversAreReported) {
  UsbDevice depthA{kMicrosoftVid, kDepthPid, 1, 2, "1-1.1", "1-1", Speed::Super, "A", true, {}};
  depthA.containerId[0] = 7;
  UsbDevice colorA{kMicrosoftVid, kColorPid, 1, 3, "1-9.2", "1-9", Speed::Super, "", true, {}};
  colorA.containerId[0] = 7;  // same unit, although on another hub path
  UsbDevice colorB{kMicrosoftVid, kColorPid, 1, 4, "1-1.2", "1-1", Speed::Super, "", true, {}};
  colorB.containerId[0] = 9;  // same hub path, but another unit's Container ID
  const auto units = pairKinects({depthA, colorB, colorA});
  ASSERT_EQ(units.size(), 2u);
  EXPECT_TRUE(units[0].pairedByContainerId);
  EXPECT_EQ(units[0].color.port, "1-9.2");
  EXPECT_FALSE(units[1].haveDepth);  // colorB: its depth device is missing
  EXPECT_NE(units[1].warnings[0].find("color device at port 1-1.2 without its depth device"),
            std::string::npos);
  EXPECT_FALSE(assignRoles(units, "A", "A").ok());
}

}  // namespace
}  // namespace nasion::hal::usb
