// The libk4a double's injected faults, seen through the live backend: an unplugged subordinate
// (captures fail, the device is gone, then opens again), a stalled master (timeouts, the stalled
// captures lost), a jump of the master's clock, random drops on the subordinate. One timeline per
// process (times from the double's time 0, the first read once the master runs), hence its own test
// executable.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "TinySession.hpp"
#include "nasion/hal/camera/k4a/K4aSource.hpp"

namespace nasion::hal {
namespace {

using Clock = std::chrono::steady_clock;

struct Read {
  double tS;  // since the master's start
  ReadStatus status;
  std::int64_t deviceUs;
};

K4aSourceOptions options(bool master) {
  K4aSourceOptions o;
  o.serial = master ? test::kMasterSerial : test::kSubordinateSerial;
  o.config = test::tinyConfig(master);
  return o;
}

TEST(K4aDoubleFaults, UnplugStallJumpAndDropAsTheBackendSeesThem) {
  const std::string dir = ::testing::TempDir() + "/nasion-k4a-double-faults";
  mkdir(dir.c_str(), 0755);
  ASSERT_TRUE(test::writeTinySession(dir, 90));
  setenv("K4A_DOUBLE_DEVICES", dir.c_str(), 1);
  setenv("NASION_K4A_LIBRARY", NASION_K4A_DOUBLE, 1);
  const std::string faults =
      "unplug:subordinate:1.0:0.5,stall:master:1.3:0.3,jump:" + std::string(test::kMasterSerial) +
      ":2.0:5000,drop:subordinate:0.3,"
      // While it is away a cable goes into its Sync Out too (a third device daisy-chained).
      "jacks:subordinate:1.2:both";
  setenv("K4A_DOUBLE_FAULTS", faults.c_str(), 1);
  std::remove((dir + "/double.log").c_str());
  setenv("K4A_DOUBLE_LOG", (dir + "/double.log").c_str(), 1);
  auto sub = K4aSource::open(options(false));
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  auto master = K4aSource::open(options(true));
  ASSERT_TRUE(master.ok()) << master.error().message;
  const auto t0 = Clock::now();
  const auto since = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  std::vector<Read> m;
  std::thread reader([&] {
    PooledCapture c;
    while (since() < 2.6) {
      const ReadStatus st = (*master)->next(c);
      m.push_back({since(), st, st == ReadStatus::Ok ? c.capture.deviceTimestampUs : 0});
      c.frame.reset();
    }
  });
  // The subordinate: read through the unplug; the source finds the device again by itself.
  std::unique_ptr<K4aSource> s = std::move(sub.value());
  const SourceHealth atOpen = s->health();
  PooledCapture c;
  double lostS = -1, backS = -1, firstAfterS = -1;
  std::uint64_t okBefore = 0, droppedBefore = 0;
  std::int64_t firstAfterUs = 0;
  int notReadyWhileAway = 0;
  std::string whileAway;
  while (since() < 2.6) {
    const ReadStatus st = s->next(c);
    const SourceHealth h = s->health();
    if (lostS < 0 && !h.connected) {
      lostS = since();
      okBefore = s->counters().captures;
      droppedBefore = s->counters().dropped;
    }
    if (lostS > 0 && backS < 0 && h.connected) backS = since();
    if (lostS > 0 && backS < 0) {
      EXPECT_EQ(st, ReadStatus::NotReady);
      if (++notReadyWhileAway == 2) {  // away: libk4a does not list it
        auto again = K4aSource::open(options(false));
        EXPECT_FALSE(again.ok());
        if (!again.ok()) whileAway = again.error().message;
      }
    }
    if (st == ReadStatus::Ok && backS > 0 && firstAfterUs == 0) {
      firstAfterUs = c.capture.deviceTimestampUs;
      firstAfterS = since();
    }
    c.frame.reset();
  }
  const SourceHealth h = s->health();
  reader.join();

  // Unplugged at 1.0 s for 0.5 s: lost within a frame period, reopened by the source after the
  // replug (it looks every 50 ms), a capture within a frame period or two of that.
  EXPECT_GT(lostS, 0.98);
  EXPECT_LT(lostS, 1.0 + 0.034 + 0.02);
  EXPECT_GT(notReadyWhileAway, 3) << "each read while away waits, then says NotReady";
  EXPECT_LT(notReadyWhileAway, 30) << "and does not spin";
  EXPECT_NE(whileAway.find("no Azure Kinect with serial " + std::string(test::kSubordinateSerial)),
            std::string::npos)
      << whileAway;
  EXPECT_NE(whileAway.find("(1 attached"), std::string::npos) << whileAway;
  EXPECT_GT(backS, 1.49);
  EXPECT_LT(backS, 1.6);
  EXPECT_GT(firstAfterS, backS);
  EXPECT_LT(firstAfterS, backS + 0.1);
  EXPECT_EQ(h.losses, 1u);
  EXPECT_EQ(h.reopens, 1u);
  EXPECT_TRUE(h.connected);
  EXPECT_GT(h.lostAtNs, 0);
  EXPECT_GT(h.reopenedAtNs, h.lostAtNs);
  // The sync jacks: as read at the open, then again at the reopen (the cable added while away).
  EXPECT_TRUE(atOpen.syncJacks.known);
  EXPECT_TRUE(atOpen.syncJacks.in);
  EXPECT_FALSE(atOpen.syncJacks.out);
  EXPECT_TRUE(h.syncJacks.known);
  EXPECT_TRUE(h.syncJacks.in);
  EXPECT_TRUE(h.syncJacks.out) << "the jacks are read again when the device is reopened";
  EXPECT_FALSE(s->info().syncJacks.out) << "info() keeps what the open read";
  // The double's log: the handle closed at the loss, the device opened and started again.
  const std::string log = test::readText(dir + "/double.log");
  const std::string serial = test::kSubordinateSerial;
  const std::size_t unplug = log.find("unplug " + serial);
  ASSERT_NE(unplug, std::string::npos) << log;
  EXPECT_NE(log.find("close " + serial, unplug), std::string::npos) << log;
  EXPECT_NE(log.find("start " + serial + " SUBORDINATE", unplug), std::string::npos) << log;
  // The capture after the replug is the recording's at that time, not where it was left.
  EXPECT_GE(firstAfterUs, test::kFirstUs + 1'450'000);
  EXPECT_LT(firstAfterUs, test::kFirstUs + 1'650'000);
  // drop:subordinate:0.3 before the unplug: about 30 of 100 captures are missing.
  ASSERT_GT(okBefore + droppedBefore, 20u);
  const double dropped =
      static_cast<double>(droppedBefore) / static_cast<double>(okBefore + droppedBefore);
  EXPECT_GT(dropped, 0.1);
  EXPECT_LT(dropped, 0.55);

  // Stalled 1.3 .. 1.6 s: timeouts, and no capture of that device time; a jump of 5 ms at 2.0 s.
  int timeouts = 0, inStall = 0, jumped = 0, afterJump = 0;
  for (const Read& r : m) {
    if (r.status == ReadStatus::NotReady && r.tS > 1.3 && r.tS < 1.7) ++timeouts;
    if (r.status != ReadStatus::Ok) continue;
    const std::int64_t rel = r.deviceUs - test::kFirstUs;
    if (rel > 1'310'000 && rel < 1'590'000) ++inStall;
    if (r.tS > 2.05) {
      ++afterJump;
      if (rel % 33'333 == 5000) ++jumped;
    }
  }
  EXPECT_GE(timeouts, 1);
  EXPECT_EQ(inStall, 0);
  EXPECT_GE(afterJump, 10);
  EXPECT_EQ(jumped, afterJump);
  std::printf(
      "[ figure ] double faults: subordinate lost at %.3f s (unplug at 1.000), reopened by the "
      "source at %.3f s (replug at 1.500), first capture %.3f s; %.0f %% dropped (p 0.3); master "
      "%d timeouts in the stall\n",
      lostS, backS, firstAfterS, 100 * dropped, timeouts);
}

}  // namespace
}  // namespace nasion::hal
