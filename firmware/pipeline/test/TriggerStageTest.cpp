// Pulses on a simulated trigger line become TriggerEvents on real DDS (loopback) and lines in the
// pulse log (through the pulse I/O stage), with the head pose interpolated at each pulse; no
// allocation per pulse. A stalled pulse log and a storming line hold the interlock low (the stage's
// fault) and lose no pulse.
#include "nasion/firmware/TriggerStage.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <memory>
#include <string>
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
  auto log = hal::gpio::PulseLog::open(logPath, {"T-1", "000000000001", "nasion test", "h"});
  ASSERT_TRUE(log.ok());
  auto queue = std::make_unique<PulseQueue>();
  PulseIoStage io(*queue, pub->get(), log->get());
  TriggerStage stage({}, kP, queue.get());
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
      io.drain();
      continue;
    }
    nasion::test::AllocationScope scope;
    const std::size_t pulses = stage.run(line, clock, history);
    io.drain();
    ASSERT_EQ(pulses, 1u) << "pulse " << i << ": pulses " << stage.filter().counters().pulses
                          << " bounces " << stage.filter().counters().bounces << " wrong edge "
                          << stage.filter().counters().wrongEdge << " storm "
                          << stage.filter().counters().stormEdges;
    allocations += scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(stage.counters().pulses, 50u);
  EXPECT_EQ(io.counters().published, 50u);
  EXPECT_EQ(io.counters().logged, 100u) << "an EDGE and a POSE row per pulse";
  EXPECT_EQ(stage.fault(), nullptr);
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
  EXPECT_EQ(lines, 7 + 100);  // the header + an EDGE and a POSE row per pulse
  std::remove(logPath.c_str());
}

struct Recorded {
  hal::ClockMapper clock{300};
  core::PoseHistory history{128};
  Recorded() {
    for (int k = 0; k < 120; ++k) {
      clock.add(k * kP, kHost0 + k * kP * 1000 + 1'000'000);
      history.add(k * kP, truth(k * kP), true);
    }
  }
};

TEST(TriggerStage, AStalledPulseLogLosesNoPulseAndIsAFault) {
  Recorded r;
  auto queue = std::make_unique<PulseQueue>();
  TriggerStage stage({}, kP, queue.get());  // nobody drains the queue: the disk is stalled
  hal::gpio::SimInput line(64);
  // 4100 pulses 2 ms apart (faster than any stimulator sustains, below the storm rate): 8200
  // records, more than the queue holds.
  const int kPulses = 4100;
  for (int i = 0; i < kPulses; ++i) {
    line.inject({kHost0 + 500'000'000 + i * 2'000'000LL, true});
    stage.run(line, r.clock, r.history);
  }
  EXPECT_EQ(stage.counters().pulses, static_cast<std::uint64_t>(kPulses));
  EXPECT_EQ(queue->size(), PulseQueue::capacity());
  EXPECT_GT(stage.pending(), 0u) << "the pulses that did not fit wait";
  EXPECT_EQ(stage.counters().pulsesLost, 0u);
  ASSERT_NE(stage.fault(), nullptr) << "a pulse log that cannot keep up holds the interlock low";
  // The disk comes back: every pulse reaches it, in order, each EDGE before its POSE.
  PulseIoStage io(*queue, nullptr, nullptr);
  std::size_t poses = 0, edges = 0;
  std::uint64_t lastSeq = 0;
  PulseRecord rec;
  for (int pass = 0; pass < 10 && (stage.pending() > 0 || queue->size() > 0); ++pass) {
    while (queue->pop(rec)) {
      if (rec.kind == hal::gpio::PulseLog::Record::Edge) {
        ++edges;
      } else {
        ASSERT_EQ(rec.pulse.seq, lastSeq + 1);
        lastSeq = rec.pulse.seq;
        ++poses;
      }
    }
    stage.run(line, r.clock, r.history);
  }
  EXPECT_EQ(poses, static_cast<std::size_t>(kPulses));
  EXPECT_EQ(edges, static_cast<std::size_t>(kPulses));
  EXPECT_EQ(stage.counters().pulsesLost, 0u);
}

TEST(TriggerStage, AStormIsAFaultAndEverySwallowedEdgeIsHandedOver) {
  Recorded r;
  auto queue = std::make_unique<PulseQueue>();
  TriggerStage stage({}, kP, queue.get());
  hal::gpio::SimInput line(4096);
  line.inject({kHost0 + 400'000'000, true});  // one real pulse first
  stage.run(line, r.clock, r.history);
  EXPECT_EQ(stage.fault(), nullptr);
  // A loose wire: 10 kHz of edges for 100 ms.
  for (int i = 0; i < 1000; ++i) line.inject({kHost0 + 500'000'000 + i * 100'000LL, i % 2 == 0});
  stage.run(line, r.clock, r.history);
  ASSERT_NE(stage.fault(), nullptr);
  EXPECT_NE(std::string(stage.fault()).find("storming"), std::string::npos);
  EXPECT_GT(stage.counters().stormEdges, 900u);
  std::size_t storms = 0;
  PulseRecord rec;
  while (queue->pop(rec)) storms += rec.kind == hal::gpio::PulseLog::Record::Storm ? 1 : 0;
  EXPECT_EQ(storms, stage.counters().stormEdges) << "every swallowed edge is on its way to the log";
  EXPECT_EQ(stage.counters().stormRowsLost, 0u);
}

TEST(PulseIoStage, AWriteErrorIsAFault) {
  const std::string path =
      ::testing::TempDir() + "/nasion-pulses-efbig-" + std::to_string(getpid()) + ".csv";
  std::remove(path.c_str());
  auto log = hal::gpio::PulseLog::open(path, {"T-2", "000000000001", "nasion test", "h"});
  ASSERT_TRUE(log.ok());
  auto queue = std::make_unique<PulseQueue>();
  PulseIoStage io(*queue, nullptr, log->get());
  PulseRecord rec;
  ASSERT_TRUE(queue->tryPush(rec));
  io.drain();
  ASSERT_FALSE(io.failed());
  // The disk is full: the file may not grow (RLIMIT_FSIZE makes write() fail with EFBIG).
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto previous = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 64;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  rec = PulseRecord{};
  ASSERT_TRUE(queue->tryPush(rec));
  io.drain();
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old), 0);
  std::signal(SIGXFSZ, previous);
  EXPECT_TRUE(io.failed());
  EXPECT_EQ(io.counters().logFailures, 1u);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace nasion::firmware
