// hil: the appliance in-process (firmware::runAppliance, every thread of the table, real Cyclone
// DDS on loopback, the simulated GPIO lines) on synthetic sessions: no heap allocation in steady
// state over a 60 s replay, an occlusion walks TRACKING -> COASTING -> LOST -> TRACKING, corrupted
// frames are skipped and counted, the trigger track's pulses all come out, and a stalled stage is
// a FAULT with the interlock low.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <vector>

#include "AllocationCounter.hpp"
#include "nasion/firmware/Appliance.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/hal/gpio/Sim.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/Random.hpp"

namespace nasion {
namespace {

using comms::PipelineState;

landmarks::Detector& detector() {
  static auto det = landmarks::Detector::create();
  return **det;
}

// A 720p session (the allocation behaviour does not depend on the resolution; 720p renders
// twice as fast as 1080p) with the subject's PHM beside it.
std::string makeSession(const std::string& name, sim::SessionOptions o) {
  auto subject = sim::makeSubject(sim::defaultAssets(), 4, detector());
  EXPECT_TRUE(subject.ok());
  o.outDir = ::testing::TempDir() + "/nasion-hil-appliance-" + name;
  o.color = core::ColorResolution::R720p;
  EXPECT_TRUE(sim::writeSession(o, *subject).ok());
  EXPECT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
  return o.outDir;
}

// The sessions are large (the 60 s one is 5 GB): each test removes its own when it ends.
struct RemoveAtEnd {
  std::string dir;
  ~RemoveAtEnd() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

// This process's resident set, MB, from /proc/self/statm with system calls only (the hook that
// reads it runs inside the counted steady state).
double rssMb() {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[128] = {};
  const ssize_t got = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (got <= 0) return 0;
  const char* resident = std::strchr(buf, ' ');
  if (resident == nullptr) return 0;
  const double pages = std::strtod(resident + 1, nullptr);
  return pages * static_cast<double>(::sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// Per frame of the steady state, C allocator calls left: Cyclone DDS's serialisation buffers
// (comms/README.md, "Allocation"); measured 2.37 malloc and 2.02 realloc per frame, libjpeg's
// 10 malloc per frame (5 per decode, two decodes) gone with the decoder's arena.
constexpr double kMallocPerFrame = 3.0;
constexpr double kReallocPerFrame = 2.5;

firmware::ApplianceConfig configFor(const std::string& dir, std::uint32_t domain) {
  firmware::ApplianceConfig c = firmware::replayDefaults(dir);
  c.ddsDomain = domain;
  c.liveView = false;
  return c;
}

TEST(HilAppliance, NothingAllocatesInSteadyStateOverA60SecondReplay) {
  sim::SessionOptions o;
  o.preset = sim::Preset::Random;
  o.durationS = 60.0;
  for (double t = 5; t < 60; t += 5) o.triggerTimesS.push_back(t);
  const std::string dir = makeSession("60s", o);
  const RemoveAtEnd cleanup{dir};
  firmware::ApplianceConfig c = configFor(dir, 73);
  c.input.fast = true;  // the same code paths, 60 s of recording in about half the time
  firmware::ApplianceHooks hooks;
  // Steady state: from the 90th pose (3 s, the pools, DDS and the trigger path warmed up) to the
  // last. Counted in every thread of the process through the global operator new.
  // The C allocator too (malloc, calloc, realloc, free; interposed, not under ASan), and the RSS.
  // The hook runs on the publish thread, one pose at a time.
  std::atomic<std::uint64_t> atStart{0}, atEnd{0};
  test::MallocCounts cStart, cEnd;
  double rssStartMb = 0, rssMinMb = 1e9, rssMaxMb = 0;
  std::size_t counted = 0;
  std::atomic<std::size_t> n{0};
  const char* mallocTrap = std::getenv("NASION_MALLOC_TRAP");  // N: the stacks of N allocations
  hooks.onPose = [&](const comms::HeadPoseMsg&, PipelineState) {
    const std::size_t k = n.fetch_add(1);
    if (k == 90) {
      atStart.store(test::allocationCount());
      cStart = test::mallocCounts();
      rssStartMb = rssMb();
      if (std::getenv("NASION_ALLOC_TRAP") != nullptr) test::armAllocationTrap(true);
    }
    if (mallocTrap != nullptr && k >= 90 && k < 90 + std::strtoul(mallocTrap, nullptr, 10))
      test::armMallocTrap(true);
    if (k >= 90 && k % 150 == 0) {  // every 5 s: the RSS stays flat
      const double mb = rssMb();
      rssMinMb = std::min(rssMinMb, mb);
      rssMaxMb = std::max(rssMaxMb, mb);
    }
    atEnd.store(test::allocationCount());
    cEnd = test::mallocCounts();
    counted = k - 90;
  };
  auto r = firmware::runAppliance(c, hooks);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const std::uint64_t steady = atEnd.load() - atStart.load();
  const test::MallocCounts cs = cEnd - cStart;
  const auto perFrame = [&](std::uint64_t v) {
    return static_cast<double>(v) / static_cast<double>(std::max<std::size_t>(counted, 1));
  };
  std::printf(
      "[ figure ] 60 s replay: %zu poses, %.2f %% valid, %llu pulses, heap allocations in "
      "steady state (poses 90..%zu, all threads): operator new %llu; C allocator %llu malloc "
      "(%.2f per frame), %llu realloc (%.2f per frame), %llu free; RSS %.1f MB at pose 90, "
      "%.1f..%.1f MB after\n",
      r->poses, 100.0 * static_cast<double>(r->valid) / static_cast<double>(r->poses),
      static_cast<unsigned long long>(r->pulses), r->poses, static_cast<unsigned long long>(steady),
      static_cast<unsigned long long>(cs.malloc), perFrame(cs.malloc),
      static_cast<unsigned long long>(cs.realloc), perFrame(cs.realloc),
      static_cast<unsigned long long>(cs.free), rssStartMb, rssMinMb, rssMaxMb);
  EXPECT_GE(r->poses, 1790u);
  EXPECT_EQ(steady, 0u);
  if (test::mallocCountingAvailable()) {
    // What is left is Cyclone DDS's write path (comms/README.md, "Allocation"): per HeadPose
    // and per ROS pose mirror one serialisation buffer grown once and freed at once.
    EXPECT_LE(perFrame(cs.malloc), kMallocPerFrame);
    EXPECT_LE(perFrame(cs.realloc), kReallocPerFrame);
    // Freed at once: what was allocated in the steady state is (nearly) all freed by its end.
    EXPECT_LE(cs.malloc, cs.free + 16) << "blocks outstanding grow";
  }
  EXPECT_LT(rssMaxMb, 400.0) << "the steady-state RSS budget";
  EXPECT_LT(rssMaxMb - rssStartMb, 8.0) << "the RSS grows in steady state";
  EXPECT_EQ(r->pulses, o.triggerTimesS.size()) << "every pulse of the trigger track comes out";
  EXPECT_EQ(r->pulsesInvalid, 0u);
  EXPECT_GT(static_cast<double>(r->valid), 0.99 * static_cast<double>(r->poses));
  EXPECT_LT(r->rmsdMm, 1.0);
}

TEST(HilAppliance, AnOcclusionGoesCoastingThenLostThenTrackingAgain) {
  sim::SessionOptions o;
  o.preset = sim::Preset::Random;
  // An operator walks slowly between the rig and the patient: each camera loses the face in turn
  // (the box goes on with the other camera's depth, DEGRADED), then both for about 0.6 s.
  o.durationS = 8.0;
  o.occlusions = {{2.0, 4.0, sim::Occlusion::Kind::Operator}};
  const std::string dir = makeSession("occlusion", o);
  const RemoveAtEnd cleanup{dir};
  firmware::ApplianceConfig c = configFor(dir, 74);
  std::mutex m;
  std::vector<PipelineState> states;  // each distinct state in order (reserved: no allocation)
  states.reserve(64);
  firmware::ApplianceHooks hooks;
  hooks.onPose = [&](const comms::HeadPoseMsg&, PipelineState s) {
    std::lock_guard<std::mutex> l(m);
    if ((states.empty() || states.back() != s) && states.size() < states.capacity())
      states.push_back(s);
  };
  auto r = firmware::runAppliance(c, hooks);
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::string seen;
  for (PipelineState s : states) seen += std::string(comms::toString(s)) + " ";
  std::printf("[ figure ] operator walking past 2.0-6.0 s: states %s\n", seen.c_str());
  const auto find = [&](PipelineState s, std::size_t from) {
    for (std::size_t i = from; i < states.size(); ++i)
      if (states[i] == s) return i;
    return states.size();
  };
  const std::size_t tracking = find(PipelineState::Tracking, 0);
  const std::size_t coasting = find(PipelineState::Coasting, tracking);
  const std::size_t lost = find(PipelineState::Lost, coasting);
  const std::size_t again = find(PipelineState::Tracking, lost);
  EXPECT_LT(tracking, states.size()) << seen;
  EXPECT_LT(coasting, states.size()) << seen;
  EXPECT_LT(lost, states.size()) << seen;
  EXPECT_LT(again, states.size()) << seen;
  EXPECT_EQ(r->finalState, PipelineState::Tracking);
  EXPECT_LT(r->rmsdMm, 2.0) << "no wrong pose published as valid during the occlusion";
}

// Damages a recording the two ways a disk or a copy does: `spans` runs of random bytes at seeded
// positions, and the start-of-image marker of every `everyJpeg`-th color frame (its image then
// cannot be decoded at all). The first 10 % of the file (headers, calibration) stays intact.
// Returns the number of frames whose marker was destroyed.
int corrupt(const std::string& path, int spans, int everyJpeg, std::uint64_t seed) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::size_t from = bytes.size() / 10;
  int destroyed = 0, seen = 0;
  for (std::size_t at = bytes.find("\xFF\xD8\xFF", from); at != std::string::npos;
       at = bytes.find("\xFF\xD8\xFF", at + 3)) {
    if (++seen % everyJpeg == 0) {
      bytes[at] = bytes[at + 1] = '\0';
      ++destroyed;
    }
  }
  core::SplitMix64 rng(seed);
  for (int i = 0; i < spans; ++i) {
    const auto at =
        from + static_cast<std::size_t>(rng.uniform() * static_cast<double>(bytes.size() * 8 / 10));
    for (std::size_t k = 0; k < 48 && at + k < bytes.size(); ++k)
      bytes[at + k] = static_cast<char>(rng.next() & 0xff);
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return destroyed;
}

TEST(HilAppliance, CorruptedFramesAreSkippedAndCountedAndNeverCrashTheService) {
  sim::SessionOptions o;
  o.preset = sim::Preset::Random;
  o.durationS = 5.0;
  o.triggerTimesS = {1.0, 2.5, 4.0};
  const std::string dir = makeSession("corrupt", o);
  const RemoveAtEnd cleanup{dir};
  const firmware::SessionPaths files = firmware::SessionPaths::in(dir);
  const int destroyed = corrupt(files.master, 12, 10, 7) + corrupt(files.subordinate, 12, 10, 8);
  ASSERT_GT(destroyed, 20);
  auto r = firmware::runAppliance(configFor(dir, 75));
  ASSERT_TRUE(r.ok()) << r.error().message;
  const std::uint64_t damaged = r->corruptBlocks[0] + r->corruptBlocks[1] + r->decodeErrors;
  std::printf(
      "[ figure ] 24 damaged spans, %d frames without a start-of-image marker: %zu poses, %zu "
      "valid, corrupt blocks %llu/%llu, decode errors %llu, rmsd %.2f mm\n",
      destroyed, r->poses, r->valid, static_cast<unsigned long long>(r->corruptBlocks[0]),
      static_cast<unsigned long long>(r->corruptBlocks[1]),
      static_cast<unsigned long long>(r->decodeErrors), r->rmsdMm);
  EXPECT_GT(damaged, 0u) << "the damage is seen and counted";
  EXPECT_GT(r->decodeErrors, 0u) << "frames that cannot be decoded are counted";
  EXPECT_GT(r->poses, 100u) << "the rest of the session is tracked";
  EXPECT_EQ(r->exitCode, 0);
  EXPECT_LT(r->rmsdMm, 2.0) << "a damaged frame never becomes a wrong valid pose";
}

TEST(HilAppliance, AStalledStageIsAFaultWithTheInterlockLow) {
  sim::SessionOptions o;
  o.preset = sim::Preset::Still;
  o.durationS = 4.0;
  const std::string dir = makeSession("stall", o);
  const RemoveAtEnd cleanup{dir};
  firmware::ApplianceConfig c = configFor(dir, 76);
  c.stallS = 0.5;
  hal::gpio::SimBackend gpio({"TMS_TRIGGER", "INTERLOCK", "LED", "HEARTBEAT", "CONFIRM"});
  firmware::ApplianceHooks hooks;
  hooks.gpio = &gpio;
  hooks.stallTrackAfter = 45;  // the track stage's heartbeat stops after 1.5 s
  std::atomic<bool> wasHigh{false};
  hooks.onPose = [&](const comms::HeadPoseMsg&, PipelineState) {
    if (gpio.output("INTERLOCK") != nullptr && gpio.output("INTERLOCK")->level())
      wasHigh.store(true);
  };
  auto r = firmware::runAppliance(c, hooks);
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::printf("[ figure ] stall: exit %d, %s, interlock high %.2f s before\n", r->exitCode,
              r->faultReason.c_str(), r->interlockHighS);
  EXPECT_TRUE(wasHigh.load()) << "tracking a still head on target, the interlock was high";
  EXPECT_EQ(r->exitCode, 3);
  EXPECT_EQ(r->faultReason, "track stage stalled");
  EXPECT_TRUE(r->interlockLowAtExit);
  EXPECT_FALSE(gpio.output("INTERLOCK")->level());
}

}  // namespace
}  // namespace nasion
