#include "nasion/firmware/Watchdog.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "nasion/board/Board.hpp"

namespace nasion::firmware {
namespace {

TEST(Watchdog, AThreadWhoseHeartbeatStopsIsStalledAndNamed) {
  Heartbeat a, b;
  Watchdog w(1000);
  ASSERT_TRUE(w.watch(a, "a stalled"));
  ASSERT_TRUE(w.watch(b, "b stalled"));
  w.start(0);
  a.beat();
  b.beat();
  EXPECT_EQ(w.check(500), nullptr);
  a.beat();  // a keeps beating, b stops
  EXPECT_EQ(w.check(1200), nullptr) << "b's last change was seen at 500";
  a.beat();
  const char* r = w.check(1600);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(std::string(r), "b stalled");
}

TEST(Watchdog, AThreadThatNeverBeatsIsStalledToo) {
  Heartbeat a;
  Watchdog w(10);
  w.watch(a, "a stalled");
  w.start(100);
  EXPECT_EQ(w.check(110), nullptr);
  EXPECT_NE(w.check(111), nullptr);
}

TEST(Watchdog, AFinishedThreadIsNoLongerWatched) {
  Heartbeat a;
  Watchdog w(10);
  w.watch(a, "a stalled");
  w.start(0);
  a.finish();
  EXPECT_EQ(w.check(1'000'000), nullptr);
}

TEST(Watchdog, TellsSystemdItLivesOncePerIntervalWithoutAnyPose) {
  // A datagram socket standing in for systemd's $NOTIFY_SOCKET.
  const std::string path = ::testing::TempDir() + "/nasion-notify-" + std::to_string(getpid());
  ::unlink(path.c_str());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  Heartbeat h;
  Watchdog w(2'000'000'000);
  w.watch(h, "h stalled");
  w.start(0);
  int sent = 0;
  for (std::int64_t t = 0; t <= 3'000'000'000; t += 50'000'000) {
    h.beat();  // the stage lives; no pose is involved
    if (w.check(t) == nullptr && w.notifyAlive(t)) ++sent;
  }
  ::unsetenv("NOTIFY_SOCKET");
  EXPECT_EQ(sent, 4) << "at 0, 1, 2 and 3 s";
  char buf[64];
  int got = 0;
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT)) > 0; ++got)
    EXPECT_EQ(std::string(buf, static_cast<std::size_t>(n)), "WATCHDOG=1");
  EXPECT_EQ(got, 4);
  ::close(fd);
  ::unlink(path.c_str());
}

TEST(Watchdog, SystemdsTimeoutIsWellAboveTheStallTime) {
  // systemd must not kill the service before its own watchdog acts (and says why).
  std::ifstream unit(std::string(NASION_SOURCE_DIR) + "/board/common/nasion.service");
  ASSERT_TRUE(unit.good());
  double watchdogSec = 0;
  for (std::string line; std::getline(unit, line);)
    if (line.rfind("WatchdogSec=", 0) == 0) watchdogSec = std::stod(line.substr(12));
  ASSERT_GT(watchdogSec, 0);
  for (std::size_t i = 0; i < board::boardCount(); ++i) {
    const std::string name(board::boardAt(i).name);
    std::ifstream yaml(std::string(NASION_SOURCE_DIR) + "/board/" + name + "/nasion.yaml");
    double stallS = 2.0;  // the default
    for (std::string line; std::getline(yaml, line);) {
      const std::size_t at = line.find("stall_s:");
      if (at != std::string::npos) stallS = std::stod(line.substr(at + 8));
    }
    EXPECT_GE(watchdogSec, 3 * stallS) << name << ": WatchdogSec three times watchdog.stall_s";
  }
}

TEST(Watchdog, CapacityIsFixed) {
  Heartbeat h;
  Watchdog w(10);
  for (std::size_t i = 0; i < Watchdog::kMaxWatched; ++i) EXPECT_TRUE(w.watch(h, "x"));
  EXPECT_FALSE(w.watch(h, "one too many"));
  EXPECT_EQ(w.watched(), Watchdog::kMaxWatched);
}

}  // namespace
}  // namespace nasion::firmware
