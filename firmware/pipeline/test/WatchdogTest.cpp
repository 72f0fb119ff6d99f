#include "nasion/firmware/Watchdog.hpp"

#include <gtest/gtest.h>

#include <string>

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

TEST(Watchdog, CapacityIsFixed) {
  Heartbeat h;
  Watchdog w(10);
  for (std::size_t i = 0; i < Watchdog::kMaxWatched; ++i) EXPECT_TRUE(w.watch(h, "x"));
  EXPECT_FALSE(w.watch(h, "one too many"));
  EXPECT_EQ(w.watched(), Watchdog::kMaxWatched);
}

}  // namespace
}  // namespace nasion::firmware
