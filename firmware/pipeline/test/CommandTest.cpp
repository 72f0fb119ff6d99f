// nasion/command through the real DDS on loopback (two participants in this process, security
// off): the pulse.io stage's policy takes or refuses each command, and the gpio stage applies
// the accepted ones exactly as presses of the confirm input (logged as CONFIRM/RELEASE rows).
// With DDS Security on, hil.dds_security shows who can write the topic at all.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "AllocationCounter.hpp"
#include "nasion/firmware/GpioStage.hpp"
#include "nasion/firmware/PulseIoStage.hpp"
#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

constexpr std::int64_t kPeriodNs = 33'333'333;

comms::DdsConfig ddsConfig() {
  comms::DdsConfig c;
  c.domainId = 170 + static_cast<std::uint32_t>(::getpid() % 40);  // apart from parallel runs
  c.cycloneConfig = "file://" NASION_SOURCE_DIR "/board/loopback/cyclonedds.xml";
  c.rosMirror = false;
  c.readCommands = true;
  return c;
}

struct Rig {
  explicit Rig(bool accept) {
    auto p = comms::Publisher::create(ddsConfig());
    EXPECT_TRUE(p.ok()) << p.error().message;
    publisher = std::move(p.value());
    auto w = comms::CommandWriter::create(ddsConfig());
    EXPECT_TRUE(w.ok()) << w.error().message;
    writer = std::move(w.value());
    io = std::make_unique<PulseIoStage>(*unused, publisher.get(), nullptr, CommandPolicy{accept});
    interlock = std::move(sim.requestOutput("INTERLOCK").value());
    GpioStageConfig c;
    c.interlock.maxPoseAgeNs = kPeriodNs * 3 / 2;
    c.interlock.maxMotionMm = 3.0;
    c.targetCheck = TargetCheck::Operator;
    stage =
        std::make_unique<GpioStage>(q, triggers, GpioLines{nullptr, interlock.get()}, c, io.get());
    for (int i = 0; i < 300 && writer->matchedReaders() == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Sends and lets the pulse.io stage read until the box has it (or 2 s pass).
  void send(comms::CommandMsg m) {
    ASSERT_GT(writer->matchedReaders(), 0) << "the box's reader never matched";
    ASSERT_TRUE(writer->send(m).ok());
    ASSERT_TRUE(writer->waitForAcks(2'000'000'000).ok());
    const PulseIoCounters before = io->counters();
    for (int i = 0; i < 200; ++i) {
      (void)io->takeCommands();
      const PulseIoCounters now = io->counters();
      if (now.commandsAccepted + now.commandsRefused >
          before.commandsAccepted + before.commandsRefused)
        return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    FAIL() << "the command never arrived";
  }
  void pose(std::int64_t hostNs, double xMm) {
    GpioPose g{hostNs / 1000, hostNs,
               hostNs,        core::Se3(core::Mat3::Identity(), core::Vec3(xMm, 0, 700)),
               true,          PipelineState::Tracking};
    ASSERT_TRUE(q.tryPush(g));
  }
  bool high() { return sim.output("INTERLOCK")->level(); }
  // The pulse log's records the gpio stage handed over, kinds only.
  std::string logged() {
    std::string s;
    PulseRecord r;
    while (records->pop(r)) {
      s += r.kind == hal::gpio::PulseLog::Record::CommandConfirm   ? "C"
           : r.kind == hal::gpio::PulseLog::Record::CommandRelease ? "R"
                                                                   : "?";
    }
    return s;
  }

  std::unique_ptr<comms::Publisher> publisher;
  std::unique_ptr<comms::CommandWriter> writer;
  std::unique_ptr<PulseQueue> unused = std::make_unique<PulseQueue>();
  std::unique_ptr<PulseQueue> records = std::make_unique<PulseQueue>();
  std::unique_ptr<PulseIoStage> io;
  hal::gpio::SimBackend sim{{"INTERLOCK"}};
  std::unique_ptr<hal::gpio::OutputLine> interlock;
  GpioQueue q;
  TriggerStage triggers{{}, kPeriodNs / 1000, records.get()};
  std::unique_ptr<GpioStage> stage;
};

comms::CommandMsg confirm(double maxMm = 0) {
  comms::CommandMsg m;
  m.kind = comms::CommandKind::Confirm;
  if (maxMm > 0) {
    m.hasLimits = true;
    m.maxMotionMm = maxMm;
    m.maxMotionDeg = 2.0;
  }
  return m;
}

TEST(Command, AConfirmationHoldsTheInterlockHighUntilTheHeadMovesPastTheLimit) {
  Rig r(true);
  const std::int64_t t0 = 1'000'000'000;
  const auto at = [&](int k) { return t0 + k * kPeriodNs; };
  r.pose(at(0), 0.0);
  r.stage->step(at(0) + 1'000'000);
  EXPECT_FALSE(r.high()) << "tracked and still, but nobody confirmed";
  r.send(confirm(5.0));  // the command's own limit: 5 mm instead of the configured 3
  r.pose(at(1), 0.2);
  r.stage->step(at(1) + 1'000'000);
  EXPECT_TRUE(r.high()) << "confirmed on nasion/command, tracked, still";
  EXPECT_EQ(r.stage->counters().confirms, 1u);
  r.pose(at(2), 4.0);  // past the configured 3 mm, within the command's 5 mm
  r.stage->step(at(2) + 1'000'000);
  EXPECT_TRUE(r.high()) << "the command's limit holds, not the configured one";
  r.pose(at(3), 6.0);  // past 5 mm
  r.stage->step(at(3) + 1'000'000);
  EXPECT_FALSE(r.high());
  r.pose(at(4), 0.0);  // and back
  r.stage->step(at(4) + 1'000'000);
  EXPECT_FALSE(r.high()) << "moving away spent the confirmation";
  r.send(confirm());
  r.pose(at(5), 0.0);
  r.stage->step(at(5) + 1'000'000);
  EXPECT_TRUE(r.high()) << "a new confirmation";
  comms::CommandMsg release;
  release.kind = comms::CommandKind::Release;
  r.send(release);
  r.pose(at(6), 0.0);
  r.stage->step(at(6) + 1'000'000);
  EXPECT_FALSE(r.high()) << "released";
  EXPECT_EQ(r.stage->counters().releases, 1u);
  EXPECT_EQ(r.logged(), "CCR") << "each command is a row of the pulse log";
  EXPECT_EQ(r.io->counters().commandsAccepted, 3u);
  EXPECT_EQ(r.io->counters().commandsRefused, 0u);
}

TEST(Command, UnauthenticatedCommandsChangeNothingUnlessTheConfigAllowsThem) {
  Rig r(false);  // security off, dds.allow_unauthenticated_commands: false
  const std::int64_t t0 = 1'000'000'000;
  r.pose(t0, 0.0);
  r.stage->step(t0 + 1'000'000);
  r.send(confirm());
  r.pose(t0 + kPeriodNs, 0.0);
  r.stage->step(t0 + kPeriodNs + 1'000'000);
  EXPECT_FALSE(r.high()) << "a command nobody authenticated raised the interlock";
  EXPECT_EQ(r.stage->counters().confirms, 0u);
  EXPECT_EQ(r.io->counters().commandsRefused, 1u);
  EXPECT_EQ(r.logged(), "");
}

TEST(Command, ACommandWithValuesNoConfigurationCouldHaveIsRefused) {
  comms::CommandMsg m = confirm(0.01);
  EXPECT_NE(commandProblem(m), nullptr) << "0.01 mm is below gpio.interlock.max_motion_mm's range";
  m = confirm();
  m.hasTarget = true;
  m.targetInHeadMm = core::Vec3(0, std::nan(""), 0);
  EXPECT_NE(commandProblem(m), nullptr) << "a NaN target";
  EXPECT_EQ(commandProblem(confirm(3.0)), nullptr);
}

TEST(Command, TakingAndApplyingCommandsAllocatesNothing) {
  Rig r(true);
  const std::int64_t t0 = 1'000'000'000;
  r.pose(t0, 0.0);
  r.stage->step(t0 + 1'000'000);
  r.send(confirm());  // the first take sizes whatever the reader sizes once
  r.logged();
  // Delivered to the box's reader (acknowledged) before the count starts: what is counted is
  // the pulse.io stage's take, its policy, the queue and the gpio stage applying the commands.
  constexpr int kCommands = 8;
  for (int k = 0; k < kCommands; ++k) {
    comms::CommandMsg m = k % 2 == 0 ? confirm(5.0) : comms::CommandMsg{};
    if (k % 2 == 1) m.kind = comms::CommandKind::Release;
    ASSERT_TRUE(r.writer->send(m).ok());
  }
  ASSERT_TRUE(r.writer->waitForAcks(2'000'000'000).ok());
  std::size_t taken = 0;
  test::MallocCounts c;
  std::uint64_t news = 0;
  {
    const test::AllocationScope scope;
    for (int i = 0; i < 200 && taken < kCommands; ++i) {
      taken += r.io->takeCommands();
      r.pose(t0 + (i + 1) * kPeriodNs, 0.0);
      r.stage->step(t0 + (i + 1) * kPeriodNs + 1'000'000);
      if (taken < kCommands) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    news = scope.count();
    c = scope.c();
  }
  std::printf(
      "[ figure ] %zu commands taken and applied: %llu operator new, C allocator %llu malloc + "
      "%llu realloc, %llu free%s\n",
      taken, static_cast<unsigned long long>(news), static_cast<unsigned long long>(c.malloc),
      static_cast<unsigned long long>(c.realloc), static_cast<unsigned long long>(c.free),
      test::mallocCountingAvailable() ? "" : " (not counted under ASan)");
  EXPECT_EQ(taken, static_cast<std::size_t>(kCommands));
  EXPECT_EQ(news, 0u);
  EXPECT_EQ(c.allocations(), 0u) << "the take fills the preallocated samples";
  EXPECT_EQ(r.stage->counters().confirms + r.stage->counters().releases, 1u + kCommands);
}

}  // namespace
}  // namespace nasion::firmware
