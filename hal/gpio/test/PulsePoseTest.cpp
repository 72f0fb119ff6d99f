#include "nasion/hal/gpio/PulsePose.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <random>
#include <sstream>

namespace nasion::hal::gpio {
namespace {

using core::Se3;
using core::Vec3;

constexpr std::int64_t kP = 33'333;
constexpr std::int64_t kHost0 = 7'000'000'000;

// Device clock = host clock / 1000 - offset; frames arrive 1 ms after their device time.
std::int64_t hostOf(std::int64_t deviceUs) {
  return kHost0 + deviceUs * 1000;
}
Se3 truth(std::int64_t deviceUs) {
  const double s = static_cast<double>(deviceUs) * 1e-6;
  return {core::expSo3(Vec3(0.1 * s, 0.3 * s, 0)), Vec3(20.0 * s, -10.0 * s, 700)};
}

struct Session {
  ClockMapper clock{300};
  core::PoseHistory history{64};
  void frames(int n) {
    for (int k = 0; k < n; ++k) {
      const std::int64_t d = k * kP;
      clock.add(d, hostOf(d) + 1'000'000);  // arrival
      history.add(d, truth(d), true);
    }
  }
};

TEST(PoseAtPulse, InterpolatesKnownPosesAtPulseInstants) {
  Session s;
  s.frames(60);
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::int64_t> when(10 * kP, 59 * kP - 1);
  for (int i = 0; i < 100; ++i) {
    const std::int64_t d = when(rng);
    // The GPIO edge's kernel time; the envelope fit maps device time to the 1 ms arrival floor.
    const std::int64_t kernelNs = hostOf(d) + 1'000'000;
    const PulsePose p =
        poseAtPulse(static_cast<std::uint64_t>(i), kernelNs, s.clock, s.history, kP);
    ASSERT_TRUE(p.valid) << i;
    EXPECT_EQ(p.kind, core::PoseQuery::Kind::Interpolated);
    EXPECT_NEAR(static_cast<double>(p.deviceUs), static_cast<double>(d), 2.0);
    EXPECT_LT((p.ref_T_head.translation() - truth(d).translation()).norm(), 1e-3);
  }
}

TEST(PoseAtPulse, ExtrapolatesOneFramePeriodAtMostThenInvalid) {
  Session s;
  s.frames(30);
  const std::int64_t last = 29 * kP;
  const PulsePose ok = poseAtPulse(1, hostOf(last + kP / 2) + 1'000'000, s.clock, s.history, kP);
  EXPECT_TRUE(ok.valid);
  EXPECT_EQ(ok.kind, core::PoseQuery::Kind::Extrapolated);
  EXPECT_NEAR(ok.ageMs, kP / 2 / 1000.0, 0.01);
  const PulsePose stale = poseAtPulse(2, hostOf(last + 2 * kP) + 1'000'000, s.clock, s.history, kP);
  EXPECT_FALSE(stale.valid);
  EXPECT_EQ(stale.kind, core::PoseQuery::Kind::Stale);
  Session empty;
  EXPECT_FALSE(poseAtPulse(3, kHost0, empty.clock, empty.history, kP).valid);
}

PulseLogHeader header(const std::string& session) {
  return {session, "000123456712", "nasion 0.2.0", "fnv1a64:0123456789abcdef"};
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream all;
  all << in.rdbuf();
  return all.str();
}

TEST(PulseLog, EveryLineIsOnDiskAsSoonAsItIsAppended) {
  const std::string path =
      ::testing::TempDir() + "/nasion-pulses-" + std::to_string(getpid()) + ".csv";
  std::remove(path.c_str());
  Session s;
  s.frames(30);
  const std::size_t headerLines = 7;
  {
    auto log = PulseLog::open(path, header("S-1"));
    ASSERT_TRUE(log.ok()) << log.error().message;
    for (int i = 1; i <= 20; ++i) {
      const PulsePose p = poseAtPulse(static_cast<std::uint64_t>(i), hostOf(i * kP) + 1'000'000,
                                      s.clock, s.history, kP);
      // The raw edge first, at once; its pose when it is known.
      ASSERT_TRUE((*log)->append(PulseLog::Record::Edge, p, 1'700'000'000'000'000'000 + i));
      ASSERT_TRUE((*log)->append(PulseLog::Record::Pose, p, 1'700'000'000'000'000'000 + i));
      // Read back through another descriptor: the line is there before the log is closed.
      std::ifstream in(path);
      std::string line, lastLine;
      std::size_t lines = 0;
      while (std::getline(in, line)) ++lines, lastLine = line;
      ASSERT_EQ(lines, headerLines + 2 * static_cast<std::size_t>(i));
      EXPECT_EQ(lastLine.rfind("POSE," + std::to_string(i) + ",", 0), 0u) << lastLine;
    }
  }
  auto again = PulseLog::open(path, header("S-1"));  // the same session: appends, no header
  ASSERT_TRUE(again.ok()) << again.error().message;
  ASSERT_TRUE((*again)->append(PulsePose{}));
  const std::string text = slurp(path);
  EXPECT_EQ(text.rfind(kPulseLogMagic, 0), 0u);
  EXPECT_NE(text.find("\n# session_id: S-1\n"), std::string::npos);
  EXPECT_NE(text.find("\n# box_serial: 000123456712\n"), std::string::npos);
  EXPECT_NE(text.find("\n# config_hash: fnv1a64:0123456789abcdef\n"), std::string::npos);
  EXPECT_NE(text.find("\n# created_wall: 20"), std::string::npos);
  EXPECT_EQ(text.find(kPulseLogColumns), text.rfind(kPulseLogColumns)) << "one header only";
  EXPECT_NE(text.find("\nEDGE,1,"), std::string::npos);
  EXPECT_NE(text.find(",1700000000000000001,"), std::string::npos) << "rows carry the wall clock";
  EXPECT_NE(text.find(",1,INTERPOLATED,"), std::string::npos);
  EXPECT_NE(text.find("POSE,0,0,0,0,0,NO_POSE,"), std::string::npos);

  // Another session's record is never appended to; nor is a file that is not a pulse log.
  const auto other = PulseLog::open(path, header("S-2"));
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.error().message.find("belongs to session 'S-1'"), std::string::npos)
      << other.error().message;
  EXPECT_EQ(slurp(path), text) << "a refused open leaves the log as it was";
  std::remove(path.c_str());
  { std::ofstream(path) << "seq,kernel_ns\n1,2\n"; }
  const auto foreign = PulseLog::open(path, header("S-1"));
  ASSERT_FALSE(foreign.ok());
  EXPECT_NE(foreign.error().message.find("offset 0"), std::string::npos);
  std::remove(path.c_str());
  const auto bad = PulseLog::open("/nonexistent-dir/pulses.csv", header("S-1"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("/nonexistent-dir/pulses.csv"), std::string::npos);
  const auto dir = PulseLog::open(::testing::TempDir(), header("S-1"));
  EXPECT_FALSE(dir.ok()) << "a directory is not a log";
}

}  // namespace
}  // namespace nasion::hal::gpio
