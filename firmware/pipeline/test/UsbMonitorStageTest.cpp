#include "nasion/firmware/UsbMonitorStage.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace nasion::firmware {
namespace {

hal::usb::KinectUnit unit(const std::string& serial, bool superSpeed) {
  hal::usb::KinectUnit u;
  u.serial = serial;
  u.haveDepth = u.haveColor = true;
  u.depth.speed = u.color.speed = superSpeed ? hal::usb::Speed::Super : hal::usb::Speed::High;
  return u;
}

TEST(UsbMonitorStage, FollowsEachRoleByItsSerial) {
  UsbMonitorStage s("000111", "000222");
  s.apply(std::vector<hal::usb::KinectUnit>{unit("000222", true), unit("000999", true)});
  EXPECT_FALSE(s.link(0).connected);
  EXPECT_TRUE(s.link(1).connected);
  EXPECT_TRUE(s.link(1).superSpeed);
  using K = hal::usb::UnitChange::Kind;
  s.apply(std::vector<hal::usb::UnitChange>{{K::Added, unit("000111", false)},
                                            {K::Removed, unit("000222", true)}});
  EXPECT_TRUE(s.link(0).connected);
  EXPECT_FALSE(s.link(0).superSpeed) << "a high-speed-only port is reported";
  EXPECT_FALSE(s.link(1).connected);
  EXPECT_EQ(s.changes(), 3u) << "the third Kinect is not ours";
}

TEST(UsbMonitorStage, UnnamedRolesGoToTheFirstUnitsSeen) {
  UsbMonitorStage s("", "");
  s.apply(std::vector<hal::usb::KinectUnit>{unit("A", true), unit("B", true), unit("C", true)});
  EXPECT_TRUE(s.link(0).connected);
  EXPECT_TRUE(s.link(1).connected);
  using K = hal::usb::UnitChange::Kind;
  s.apply(std::vector<hal::usb::UnitChange>{{K::Removed, unit("A", true)}});
  EXPECT_FALSE(s.link(0).connected);
  EXPECT_TRUE(s.link(1).connected);
}

TEST(UsbMonitorStage, RunsOnTheRealMonitorUntilStopped) {
  auto monitor = hal::usb::KinectMonitor::create();
  if (!monitor.ok()) GTEST_SKIP() << "libusb: " << monitor.error().message;
  UsbMonitorStage s("", "");
  std::atomic<bool> stop{false};
  std::thread t([&] { s.run(**monitor, stop, 20); });
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  stop.store(true);
  t.join();
  EXPECT_GT(s.heartbeat().beats(), 1u);
  EXPECT_TRUE(s.heartbeat().finished());
  EXPECT_FALSE(s.link(0).connected) << "this machine has no Kinect";
}

}  // namespace
}  // namespace nasion::firmware
