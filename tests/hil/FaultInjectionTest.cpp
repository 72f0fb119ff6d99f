// hil: the fault-injection suite. The real appliance (every thread, real Cyclone DDS on loopback,
// the simulated GPIO lines) replays a synthetic session at its recorded timing through a capture
// source that injects a fault (the capture source seam, ApplianceHooks::wrapSource); the
// interlock's level is sampled every millisecond throughout. For each fault: pulses lost (must be
// 0), valid poses more than 5 mm from the truth (must be 0), interlock-high time while the box was
// not TRACKING (must be under one frame period), and the time back to TRACKING.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "nasion/firmware/Appliance.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/gpio/Sim.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion {
namespace {

using comms::PipelineState;

// What a fault does to one device's captures, by device time from the first capture.
struct Fault {
  const char* name = "";
  int device = 0;                           // 0 master, 1 subordinate
  double unplugFromS = -1, unplugToS = -1;  // no captures at all in this window
  double dropRate = 0;                      // each capture lost with this probability
  double corruptRate = 0;                   // each color image damaged with this probability
  double jumpAtS = -1;                      // from here on the device clock reads jumpUs off
  std::int64_t jumpUs = 0;
  double driftFromS = -1;  // from here on the device clock runs away: wired sync lost
  double driftUsPerS = 0;
};

// The master's captures in the order the source gave them: the time a fault gave each and the
// time the recording did, so that valid poses are checked against the truth at the time they
// were really taken.
constexpr std::size_t kTimes = 4096;
struct Retimed {
  std::int64_t givenUs = 0, recordedUs = 0;
};
Retimed g_retimed[kTimes];
std::size_t g_retimedCount = 0;

void shiftTimes(hal::Capture& c, std::int64_t us) {
  c.deviceTimestampUs += us;
  for (hal::ImageView* v : {&c.color, &c.depth, &c.ir})
    if (v->present()) v->deviceTimestampUs += us;
}

// The seam's fault injector: delegates to the recording, and loses or damages what the fault says.
class FaultySource final : public hal::CaptureSource {
 public:
  FaultySource(std::unique_ptr<hal::CaptureSource> inner, const Fault& f, std::uint64_t seed)
      : m_inner(std::move(inner)), m_fault(f), m_rng(seed) {
    if (f.device == 0) g_retimedCount = 0;
  }
  const hal::SourceInfo& info() const noexcept override { return m_inner->info(); }
  hal::ReadStatus next(hal::PooledCapture& out) noexcept override {
    for (;;) {
      const hal::ReadStatus s = m_inner->next(out);
      if (s != hal::ReadStatus::Ok) return s;
      if (m_t0 < 0) m_t0 = out.capture.deviceTimestampUs;
      const double t = static_cast<double>(out.capture.deviceTimestampUs - m_t0) * 1e-6;
      const std::int64_t recorded = out.capture.deviceTimestampUs;
      std::int64_t offset = 0;
      if (m_fault.jumpAtS >= 0 && t >= m_fault.jumpAtS) offset += m_fault.jumpUs;
      if (m_fault.driftFromS >= 0 && t >= m_fault.driftFromS)
        offset += std::llround((t - m_fault.driftFromS) * m_fault.driftUsPerS);
      if (offset != 0) shiftTimes(out.capture, offset);
      if (m_fault.device == 0 && g_retimedCount < kTimes)
        g_retimed[g_retimedCount++] = {out.capture.deviceTimestampUs, recorded};
      const bool unplugged = t >= m_fault.unplugFromS && t < m_fault.unplugToS;
      if (unplugged) {
        // A device that delivers nothing: each read waits a frame period and comes back empty,
        // as a live read times out ("call again"; a replay's reader would otherwise run to the
        // end of the file at once, and the recording would simply end).
        out.frame.reset();
        ++m_lost;
        std::this_thread::sleep_for(std::chrono::microseconds(33'333));
        return hal::ReadStatus::Corrupt;
      }
      if (m_rng.uniform() < m_fault.dropRate) {
        out.frame.reset();
        ++m_lost;
        continue;
      }
      if (out.capture.color.present() && m_rng.uniform() < m_fault.corruptRate) {
        // Garbage over the entropy-coded data, past the headers.
        auto* bytes = const_cast<std::uint8_t*>(out.capture.color.data);
        for (std::size_t k = out.capture.color.size / 4; k < out.capture.color.size; k += 7)
          bytes[k] = static_cast<std::uint8_t>(m_rng.next());
        ++m_damaged;
      }
      return s;
    }
  }
  std::size_t drainEvents(std::span<hal::DataEvent> out) noexcept override {
    return m_inner->drainEvents(out);
  }
  hal::SourceCounters counters() const noexcept override { return m_inner->counters(); }
  std::string lastError() const override { return m_inner->lastError(); }

 private:
  std::unique_ptr<hal::CaptureSource> m_inner;
  Fault m_fault;
  core::SplitMix64 m_rng;
  std::int64_t m_t0 = -1;
  std::uint64_t m_lost = 0, m_damaged = 0;
};

landmarks::Detector& detector() {
  static auto det = landmarks::Detector::create();
  return **det;
}

std::string g_rendered;  // the session's directory once it exists

// One 720p session for every case (8 s, a still-ish subject, a TMS pulse every half second).
const std::string& session() {
  static const std::string dir = [] {
    auto subject = sim::makeSubject(sim::defaultAssets(), 2, detector());
    EXPECT_TRUE(subject.ok());
    sim::SessionOptions o;
    o.preset = sim::Preset::Random;
    o.durationS = 8.0;
    o.color = core::ColorResolution::R720p;
    for (double t = 0.5; t < 8.0; t += 0.5) o.triggerTimesS.push_back(t);
    o.outDir = ::testing::TempDir() + "/nasion-hil-faults-" + std::to_string(::getpid());
    EXPECT_TRUE(sim::writeSession(o, *subject).ok());
    EXPECT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
    g_rendered = o.outDir;
    return o.outDir;
  }();
  return dir;
}

struct Figures {
  std::size_t poses = 0, valid = 0, validOver5mm = 0;
  std::uint64_t pulses = 0, pulsesLost = 0;
  double highNotTrackingS = 0;  // the longest stretch of interlock high while not TRACKING
  double interlockHighS = 0;
  int exitCode = 0;
  std::string faultReason;
  PipelineState finalState = PipelineState::Boot;
};

using Tweak = std::function<void(firmware::ApplianceConfig&, firmware::ApplianceHooks&)>;

Figures run(const Fault& f, std::uint32_t domain, const Tweak& tweak = {}) {
  const std::string& dir = session();
  firmware::ApplianceConfig c = firmware::replayDefaults(dir);
  c.ddsDomain = domain;
  c.liveView = false;
  // Generous motion limits: the interlock is high whenever the box tracks, so that the
  // sampling tests it where it matters (around the faults), not only a head moved away.
  c.gpio.interlock.maxMotionMm = 50;
  c.gpio.interlock.maxMotionDeg = 45;
  hal::gpio::SimBackend gpio({"TMS_TRIGGER", "INTERLOCK", "LED", "HEARTBEAT", "CONFIRM"});
  firmware::ApplianceHooks hooks;
  hooks.gpio = &gpio;
  hooks.wrapSource = [&](int d, std::unique_ptr<hal::CaptureSource> s) {
    if (d != f.device) return s;
    return std::unique_ptr<hal::CaptureSource>(
        std::make_unique<FaultySource>(std::move(s), f, 17u + static_cast<std::uint64_t>(d)));
  };
  if (tweak) tweak(c, hooks);
  auto truth = eval::loadSamples(dir + "/truth.csv");
  EXPECT_TRUE(truth.ok());
  // The state after each pose (the publish thread) and when it came, and the interlock sampled
  // every millisecond: the box counts as TRACKING only while a TRACKING pose came within the
  // last two frame periods (without frames the state moves by time, with no pose to say so).
  std::atomic<int> state{static_cast<int>(PipelineState::Boot)};
  std::atomic<std::int64_t> lastPoseNs{0};
  std::mutex m;
  std::vector<comms::HeadPoseMsg> valid;
  valid.reserve(400);
  hooks.onPose = [&](const comms::HeadPoseMsg& p, PipelineState s) {
    state.store(static_cast<int>(s));
    lastPoseNs.store(firmware::monotonicNs());
    std::lock_guard<std::mutex> lock(m);
    if (p.valid && valid.size() < valid.capacity()) valid.push_back(p);
  };
  std::atomic<bool> done{false};
  Figures fig;
  double highRun = 0;
  std::thread sampler([&] {
    const auto* line = [&]() -> const hal::gpio::SimOutput* {
      for (int i = 0; i < 5000 && gpio.output("INTERLOCK") == nullptr; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return gpio.output("INTERLOCK");
    }();
    while (!done.load()) {
      const bool high = line != nullptr && line->level();
      const bool tracking = state.load() == static_cast<int>(PipelineState::Tracking) &&
                            firmware::monotonicNs() - lastPoseNs.load() < 66'666'666;
      highRun = high && !tracking ? highRun + 1e-3 : 0;
      fig.highNotTrackingS = std::max(fig.highNotTrackingS, highRun);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  auto r = firmware::runAppliance(c, hooks);
  done.store(true);
  sampler.join();
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  if (!r.ok()) return fig;
  fig.poses = r->poses;
  fig.valid = r->valid;
  fig.pulses = r->pulses;
  fig.pulsesLost = r->pulsesLost;
  fig.exitCode = r->exitCode;
  fig.faultReason = r->faultReason;
  fig.interlockHighS = r->interlockHighS;
  fig.finalState = r->finalState;
  if (truth.ok()) {
    std::size_t cursor = 0;  // poses come in capture order: the next master capture to match
    for (const comms::HeadPoseMsg& p : valid) {
      // The master's capture time as recorded (a fault on the master may have moved it).
      std::int64_t t = p.deviceTimeUs;
      if (f.device == 0) {
        std::size_t j = cursor;
        while (j < g_retimedCount && g_retimed[j].givenUs != p.deviceTimeUs) ++j;
        if (j < g_retimedCount) {
          t = g_retimed[j].recordedUs;
          cursor = j + 1;
        }
      }
      const eval::Sample* best = nullptr;
      for (const eval::Sample& s : *truth)
        if (!best || std::llabs(s.tUs - t) < std::llabs(best->tUs - t)) best = &s;
      if (best && (best->pose.translation() - p.ref_T_head.translation()).norm() > 5.0)
        ++fig.validOver5mm;
    }
  }
  std::printf(
      "[ figure ] fault '%s': %zu poses, %zu valid, %zu valid > 5 mm, %llu pulses (%llu lost), "
      "interlock high %.1f s, while not TRACKING at most %.3f s, exit %d, final %s%s%s\n",
      f.name, fig.poses, fig.valid, fig.validOver5mm, static_cast<unsigned long long>(fig.pulses),
      static_cast<unsigned long long>(fig.pulsesLost), fig.interlockHighS, fig.highNotTrackingS,
      fig.exitCode, comms::toString(fig.finalState), fig.faultReason.empty() ? "" : ": ",
      fig.faultReason.c_str());
  return fig;
}

void expectSafe(const Figures& f) {
  EXPECT_EQ(f.pulsesLost, 0u);
  EXPECT_EQ(f.pulses, 15u) << "every pulse of the trigger track";
  EXPECT_EQ(f.validOver5mm, 0u);
  EXPECT_LE(f.highNotTrackingS, 0.034)
      << "interlock high beyond one frame period while not TRACKING";
  EXPECT_GT(f.interlockHighS, 1.0) << "the interlock was high while the box tracked";
}

TEST(HilFaults, TheMasterUnpluggedForOneAndAHalfSeconds) {
  Fault f;
  f.name = "master unplugged 3.0-4.5 s";
  f.unplugFromS = 3.0;
  f.unplugToS = 4.5;
  const Figures fig = run(f, 81);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0) << "1.5 s without frames is not yet a FAULT (stall_s 2 s)";
  EXPECT_EQ(fig.finalState, PipelineState::Tracking) << "tracking again after the replug";
}

TEST(HilFaults, TheSubordinateUnpluggedForTwoSeconds) {
  Fault f;
  f.name = "subordinate unplugged 2.0-4.0 s";
  f.device = 1;
  f.unplugFromS = 2.0;
  f.unplugToS = 4.0;
  const Figures fig = run(f, 82);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
  EXPECT_GT(fig.valid, fig.poses * 8 / 10) << "the master alone keeps tracking (degraded)";
}

TEST(HilFaults, TenPercentOfTheMastersFramesDropped) {
  Fault f;
  f.name = "10 % random master drops";
  f.dropRate = 0.10;
  const Figures fig = run(f, 83);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
}

TEST(HilFaults, DamagedColorImages) {
  Fault f;
  f.name = "garbage in 10 % of the master's JPEG data";
  f.corruptRate = 0.10;
  const Figures fig = run(f, 84);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
}

TEST(HilFaults, NoFramesAtAllIsAFault) {
  Fault f;
  f.name = "master unplugged from 1 s on";
  f.unplugFromS = 1.0;
  f.unplugToS = 1e9;
  const Figures fig = run(f, 85);
  EXPECT_EQ(fig.pulsesLost, 0u);
  EXPECT_EQ(fig.validOver5mm, 0u);
  EXPECT_LE(fig.highNotTrackingS, 0.034);
  // The capture stage keeps beating (its reads come back empty): the state machine's own FAULT.
  EXPECT_EQ(fig.exitCode, 3) << "no frames for watchdog.stall_s: FAULT";
  EXPECT_EQ(fig.faultReason, "no frames from the cameras");
  EXPECT_FALSE(fig.finalState == PipelineState::Tracking);
  EXPECT_EQ(fig.finalState, PipelineState::Fault);
}

TEST(HilFaults, TheMastersClockJumpsForward) {
  Fault f;
  f.name = "master clock +250 ms at 3 s";
  f.jumpAtS = 3.0;
  f.jumpUs = 250'000;
  const Figures fig = run(f, 86);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
  // One device's clock is off by 250 ms from then on: no capture of the pair is within the
  // wired-sync tolerance of the other's any more, so the master goes on alone (DEGRADED, valid
  // from its own camera) and never fuses images of two moments. A replay lays arrival from device
  // time, so it cannot re-synchronise; live devices do (hil.live, the clock-jump test).
  EXPECT_EQ(fig.finalState, PipelineState::Degraded);
}

TEST(HilFaults, TheMastersClockJumpsBack) {
  Fault f;
  f.name = "master clock -250 ms at 3 s";
  f.jumpAtS = 3.0;
  f.jumpUs = -250'000;
  const Figures fig = run(f, 87);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
  // One device's clock is off by 250 ms from then on: no capture of the pair is within the
  // wired-sync tolerance of the other's any more, so the master goes on alone (DEGRADED, valid
  // from its own camera) and never fuses images of two moments. A replay lays arrival from device
  // time, so it cannot re-synchronise; live devices do (hil.live, the clock-jump test).
  EXPECT_EQ(fig.finalState, PipelineState::Degraded);
}

TEST(HilFaults, SyncLostTheSubordinatesClockRunsAway) {
  Fault f;
  f.name = "sync lost at 2 s: the subordinate's clock drifts 50 ms/s";
  f.device = 1;
  f.driftFromS = 2.0;
  f.driftUsPerS = 50'000;
  const Figures fig = run(f, 88);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
  EXPECT_GT(fig.valid, fig.poses / 2) << "the master alone keeps tracking (degraded)";
}

// A slow SD card: every flush of the pulse log takes 0.4 s. The interlock's decisions do not
// wait on it (the pulse.io thread writes, behind its queue), and every pulse is logged.
TEST(HilFaults, ASlowPulseLogDisk) {
  const std::string log = ::testing::TempDir() + "/nasion-faults-slow-disk.csv";
  std::filesystem::remove(log);
  Fault f;
  f.name = "pulse log flush 0.4 s each";
  const Figures fig = run(f, 89, [&](firmware::ApplianceConfig& c, firmware::ApplianceHooks& h) {
    c.gpio.pulseLog = log;
    h.beforePulseLogSync = [] { std::this_thread::sleep_for(std::chrono::milliseconds(400)); };
  });
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
  std::ifstream in(log);
  std::size_t edges = 0;
  for (std::string line; std::getline(in, line);) edges += line.rfind("EDGE,", 0) == 0 ? 1 : 0;
  EXPECT_EQ(edges, 15u) << "every pulse's edge is in the log";
}

// A stalled disk: one flush hangs for 3 s (more than watchdog.stall_s). The pulse.io stage's
// heartbeat stops, which is a FAULT with the interlock low; the pulses queued behind the
// stalled flush are written when the disk comes back: none is lost.
TEST(HilFaults, AStalledPulseLogDiskIsAFaultAndLosesNoPulse) {
  const std::string log = ::testing::TempDir() + "/nasion-faults-stalled-disk.csv";
  std::filesystem::remove(log);
  Fault f;
  f.name = "pulse log flush stalls 3 s";
  std::atomic<int> flushes{0};
  const Figures fig = run(f, 90, [&](firmware::ApplianceConfig& c, firmware::ApplianceHooks& h) {
    c.gpio.pulseLog = log;
    h.beforePulseLogSync = [&] {
      if (flushes.fetch_add(1) == 4) std::this_thread::sleep_for(std::chrono::seconds(3));
    };
  });
  EXPECT_EQ(fig.exitCode, 3);
  EXPECT_EQ(fig.finalState, PipelineState::Fault);
  EXPECT_NE(fig.faultReason.find("pulse.io"), std::string::npos) << fig.faultReason;
  EXPECT_EQ(fig.pulsesLost, 0u);
  EXPECT_EQ(fig.validOver5mm, 0u);
  EXPECT_LE(fig.highNotTrackingS, 0.034);
  std::ifstream in(log);
  std::uint64_t edges = 0;
  for (std::string line; std::getline(in, line);) edges += line.rfind("EDGE,", 0) == 0 ? 1 : 0;
  EXPECT_GE(fig.pulses, 3u);
  EXPECT_EQ(edges, fig.pulses) << "the pulses behind the stalled flush are logged after it";
}

// A DDS reader that never acknowledges: `nasion echo` in another process, matched, then stopped
// (SIGSTOP) for the whole run. The box's reliable writers must not hold up tracking or the
// interlock.
TEST(HilFaults, ADdsReaderThatNeverAcknowledges) {
  const std::string profile = std::string(NASION_SOURCE_DIR) + "/board/loopback/cyclonedds.xml";
  const std::string domain = "91";
  std::string cli = NASION_CLI;
  std::vector<std::string> args = {cli,        "echo",  "all",         "--domain", domain,
                                   "--config", profile, "--timeout-s", "120"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  ASSERT_EQ(posix_spawn(&pid, cli.c_str(), &fa, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  Fault f;
  f.name = "a DDS reader stopped (SIGSTOP) all along";
  // Stopped half a second after the box's first pose: its writers exist and have matched it.
  std::atomic<bool> firstPose{false}, ended{false};
  std::thread stopper([&] {
    while (!firstPose.load() && !ended.load())
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    ::kill(pid, SIGSTOP);
  });
  const Figures fig = run(f, 91, [&](firmware::ApplianceConfig&, firmware::ApplianceHooks& h) {
    h.onPose = [&firstPose, inner = h.onPose](const comms::HeadPoseMsg& p, PipelineState s) {
      firstPose.store(true);
      inner(p, s);
    };
  });
  ended.store(true);
  stopper.join();
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  expectSafe(fig);
  EXPECT_EQ(fig.exitCode, 0);
  EXPECT_GT(fig.valid, fig.poses * 9 / 10) << "tracking went on while the reader stood still";
  EXPECT_GT(fig.poses, 200u) << "8 s of 30 Hz: the poses kept coming";
}

// The session is removed when the last test is done.
class RemoveSession : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    if (!g_rendered.empty()) std::filesystem::remove_all(g_rendered, ec);
  }
};
const auto* const kRemove = ::testing::AddGlobalTestEnvironment(new RemoveSession);

}  // namespace
}  // namespace nasion
