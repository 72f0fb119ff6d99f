// Pulses on a simulated trigger line become TriggerEvents on real DDS (loopback) and lines in the
// pulse log, with the head pose interpolated at each pulse; no allocation per pulse.
#include "nasion/firmware/TriggerStage.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>
#include <vector>

#include "AllocationCounter.hpp"
#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

using core::Se3;
using core::Vec3;

constexpr std::int64_t kP = 33'333;
constexpr std::int64_t kHost0 = 9'000'000'000;

Se3 truth(std::int64_t us) {
  const double s = static_cast<double>(us) * 1e-6;
  return {core::expSo3(Vec3(0, 0.2 * s, 0.05 * s)), Vec3(15.0 * s, 0, 690)};
}

TEST(TriggerStage, EveryPulseIsLoggedAndPublishedWithItsPose) {
  hal::ClockMapper clock(300);
  core::PoseHistory history(128);
  for (int k = 0; k < 120; ++k) {
    clock.add(k * kP, kHost0 + k * kP * 1000 + 1'000'000);
    history.add(k * kP, truth(k * kP), true);
  }
  comms::DdsConfig c;
  c.domainId = 72;
  c.cycloneConfig =
      std::string("file://") + NASION_TEST_DATA_DIR + "/../../board/loopback/cyclonedds.xml";
  auto sub = comms::Subscriber::create(c, std::vector<comms::Topic>{comms::Topic::TriggerEvent});
  ASSERT_TRUE(sub.ok()) << sub.error().message;
  auto pub = comms::Publisher::create(c);
  ASSERT_TRUE(pub.ok()) << pub.error().message;
  for (int i = 0; i < 200 && (*pub)->matchedReaders(comms::Topic::TriggerEvent) == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::string logPath =
      ::testing::TempDir() + "/nasion-stage-" + std::to_string(getpid()) + ".csv";
  std::remove(logPath.c_str());
  auto log = hal::gpio::PulseLog::open(logPath);
  ASSERT_TRUE(log.ok());
  TriggerStage stage({}, kP, pub->get(), log->get());
  hal::gpio::SimInput line;

  // 50 pulses at 10 Hz with contact bounce, inside the recorded span (device 0.5 s .. 3.9 s).
  auto pulseAt = [&](int i) -> std::int64_t { return 500'000 + i * 70'000LL; };  // device us
  std::uint64_t allocations = 0;
  for (int i = 0; i < 50; ++i) {
    const std::int64_t kernel = kHost0 + pulseAt(i) * 1000 + 1'000'000;
    line.inject({kernel, true});
    line.inject({kernel + 30'000, false});
    line.inject({kernel + 60'000, true});  // bounce
    if (i == 0) {
      ASSERT_EQ(stage.run(line, clock, history), 1u);  // warm-up
      continue;
    }
    nasion::test::AllocationScope scope;
    ASSERT_EQ(stage.run(line, clock, history), 1u)
        << "pulse " << i << ": pulses " << stage.filter().counters().pulses << " bounces "
        << stage.filter().counters().bounces << " wrong edge "
        << stage.filter().counters().wrongEdge << " storm " << stage.filter().counters().stormEdges;
    allocations += scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(stage.counters().pulses, 50u);
  EXPECT_EQ(stage.counters().published, 50u);
  EXPECT_EQ(stage.counters().invalidPoses, 0u);
  EXPECT_EQ(stage.filter().counters().bounces, 50u);

  std::vector<comms::Sample> got(64);
  std::vector<comms::TriggerEventMsg> events;
  for (int i = 0; i < 50 && events.size() < 50; ++i) {
    auto n = (*sub)->take(got, 100'000'000);
    ASSERT_TRUE(n.ok());
    for (std::size_t k = 0; k < *n; ++k) events.push_back(got[k].trigger);
  }
  ASSERT_EQ(events.size(), 50u);
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].seq, i + 1);
    EXPECT_TRUE(events[i].poseValid);
    EXPECT_NEAR(static_cast<double>(events[i].deviceTimeUs),
                static_cast<double>(pulseAt(static_cast<int>(i))), 2.0);
    EXPECT_LT(
        (events[i].ref_T_head.translation() - truth(pulseAt(static_cast<int>(i))).translation())
            .norm(),
        0.01);
  }
  std::ifstream in(logPath);
  int lines = 0;
  for (std::string l; std::getline(in, l);) ++lines;
  EXPECT_EQ(lines, 51);  // header + one line per pulse
  std::remove(logPath.c_str());
}

}  // namespace
}  // namespace nasion::firmware
