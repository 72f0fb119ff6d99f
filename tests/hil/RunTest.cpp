// hil: `nasion run --replay` as a process, `nasion echo` in another, over real Cyclone DDS on
// loopback; SIGTERM shuts the appliance down within a second; a killed or crashing appliance,
// watched through the simulated lines' mirror (hal/gpio SimMirror.hpp): the heartbeat stops, so the
// board's watchdog relay opens within a frame period, and a crash drives the interlock low.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "nasion/hal/gpio/SimMirror.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion {
namespace {

std::string g_nasion;
const std::string kConfig = std::string(NASION_SOURCE_DIR) + "/board/loopback/cyclonedds.xml";

// Subject 4 rendered into the session o describes (720p, 4 s unless o says otherwise), with its
// PHM: the session directory.
std::string render(sim::SessionOptions o) {
  auto det = landmarks::Detector::create();
  auto subject = sim::makeSubject(sim::defaultAssets(), 4, **det);
  EXPECT_TRUE(subject.ok());
  EXPECT_TRUE(sim::writeSession(o, *subject).ok());
  EXPECT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
  return o.outDir;
}

sim::SessionOptions options(const char* name, sim::Preset preset) {
  sim::SessionOptions o;
  o.outDir = ::testing::TempDir() + "/" + name;
  o.color = core::ColorResolution::R720p;
  o.preset = preset;
  o.durationS = 4.0;
  return o;
}

const std::string& session() {
  static const std::string dir = [] {
    sim::SessionOptions o = options("nasion-hil-run", sim::Preset::Random);
    o.triggerTimesS = {1.0, 2.0, 3.0};
    return render(o);
  }();
  return dir;
}

pid_t spawn(const std::string& cmd) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

int waitExit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(HilRun, PosesReachAnotherProcessOverDdsAndMatchTheTruth) {
  const std::string dir = session();
  const std::string echoOut = ::testing::TempDir() + "/nasion-hil-echo.txt";
  const std::string poses = ::testing::TempDir() + "/nasion-hil-run-poses.csv";
  const pid_t echo =
      spawn(g_nasion + " echo head_pose --count 100 --timeout-s 30 --domain 66 --config " +
            kConfig + " > " + echoOut + " 2>&1");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const pid_t run = spawn(g_nasion + " run --replay " + dir + " --quiet --domain 66 --dds-config " +
                          kConfig + " --poses-out " + poses + " > /dev/null 2>&1");
  EXPECT_EQ(waitExit(run), 0);
  EXPECT_EQ(waitExit(echo), 0) << "echo did not receive 100 HeadPose samples";
  auto est = eval::loadSamples(poses);
  auto truth = eval::loadSamples(dir + "/truth.csv");
  ASSERT_TRUE(est.ok() && truth.ok());
  EXPECT_GE(est->size(), 110u);  // 120 captures; a few may be skipped by the newest-pair policy
  const eval::Report r = eval::compare(*est, *truth);
  std::printf(
      "[ figure ] nasion run (paced, 720p): %zu poses, translation RMSD %.3f mm, rotation %.3f "
      "deg, failures %.2f %%\n",
      est->size(), r.overall.translationRmsdMm, r.overall.rotationRmsdDeg,
      r.overall.failureRatePct);
  EXPECT_LT(r.overall.translationRmsdMm, 1.5);
  EXPECT_LT(r.overall.rotationRmsdDeg, 0.8);
  EXPECT_LT(r.overall.failureRatePct, 2.0);
}

TEST(HilRun, ADeviceDropForTwoSecondsIsDegradedAndRecovers) {
  static const std::string dir = [] {
    sim::SessionOptions o = options("nasion-hil-run-drop", sim::Preset::Random);
    o.durationS = 5.0;
    o.drops.push_back({1, 1.5, 2.0});  // the subordinate's frames, 1.5 s .. 3.5 s
    return render(o);
  }();
  const std::string poses = ::testing::TempDir() + "/nasion-hil-run-drop.csv";
  const pid_t run = spawn(g_nasion + " run --replay " + dir + " --quiet --domain 68 --dds-config " +
                          kConfig + " --poses-out " + poses + " > /dev/null 2>&1");
  ASSERT_EQ(waitExit(run), 0);
  // The state column (after the Pose CSV columns): DEGRADED inside the drop, TRACKING after it.
  FILE* f = std::fopen(poses.c_str(), "r");
  ASSERT_NE(f, nullptr);
  char line[512];
  ASSERT_NE(std::fgets(line, sizeof line, f), nullptr);  // header
  int degradedInside = 0, inside = 0, trackingAfter = 0, after = 0;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    const std::string l = line;
    const double t =
        static_cast<double>(std::stoll(l.substr(0, l.find(',')))) * 1e-6 - 0.5;  // session seconds
    const bool degraded = l.find(",DEGRADED,") != std::string::npos;
    const bool tracking = l.find(",TRACKING,") != std::string::npos;
    const bool valid = l.find(",1,", l.find(',') + 1) == l.find(',', l.find(',') + 1);
    if (t > 1.7 && t < 3.4) {
      ++inside;
      if (degraded && valid) ++degradedInside;
    }
    if (t > 3.8) {
      ++after;
      if (tracking) ++trackingAfter;
    }
  }
  std::fclose(f);
  std::printf(
      "[ figure ] subordinate dropped 2 s: %d/%d poses DEGRADED (valid) inside, %d/%d TRACKING "
      "after\n",
      degradedInside, inside, trackingAfter, after);
  EXPECT_GT(inside, 40);
  EXPECT_GE(degradedInside, inside * 9 / 10)
      << "the box keeps tracking with the master alone, flagged";
  EXPECT_GE(trackingAfter, after * 9 / 10) << "and recovers when the subordinate is back";
}

// The text of a file (empty when it cannot be read).
std::string slurp(const std::string& path) {
  std::string text;
  if (std::FILE* f = std::fopen(path.c_str(), "r")) {
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    std::fclose(f);
  }
  return text;
}

// Polls `path` (a spawned process's output, removed before the spawn) for `line`, up to 30 s.
bool waitForLine(const std::string& path, const std::string& line) {
  const auto give = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (slurp(path).find(line) == std::string::npos && std::chrono::steady_clock::now() < give)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return slurp(path).find(line) != std::string::npos;
}

// The N of "pairs formed N" in a command's output, -1 when it is not there.
long pairsFormed(const std::string& text) {
  const std::size_t at = text.find("pairs formed ");
  return at == std::string::npos ? -1 : std::stol(text.substr(at + 13));
}

// Rows of a Pose CSV and, of them, those whose `degraded` column (the CSV of `nasion track`)
// has no subordinate bit: the master tracked with its subordinate.
void countRows(const std::string& csv, std::size_t& rows, std::size_t& withSubordinate) {
  rows = withSubordinate = 0;
  std::size_t degradedColumn = std::string::npos, start = 0, line = 0;
  while (start < csv.size()) {
    std::size_t end = csv.find('\n', start);
    if (end == std::string::npos) end = csv.size();
    std::vector<std::string> cols;
    for (std::size_t a = start; a <= end;) {
      std::size_t b = csv.find(',', a);
      if (b == std::string::npos || b > end) b = end;
      cols.push_back(csv.substr(a, b - a));
      a = b + 1;
    }
    if (line++ == 0) {
      for (std::size_t i = 0; i < cols.size(); ++i)
        if (cols[i] == "degraded") degradedColumn = i;
    } else if (!cols.empty() && !cols[0].empty()) {
      ++rows;
      if (degradedColumn < cols.size() && (std::stoul(cols[degradedColumn]) & 10u) == 0)
        ++withSubordinate;
    }
    start = end + 1;
  }
}

TEST(HilRun, EveryPathTracksEveryPairTheRecordingsAllow) {
  sim::SessionOptions o;
  o.outDir = ::testing::TempDir() + "/nasion-hil-run-random-drops";
  o.color = core::ColorResolution::R720p;
  o.preset = sim::Preset::Random;
  o.durationS = 4.0;
  o.seed = 21;
  o.randomDropProbability = 0.08;  // of the subordinate's frames
  {
    auto det = landmarks::Detector::create();
    auto subject = sim::makeSubject(sim::defaultAssets(), 4, **det);
    ASSERT_TRUE(subject.ok());
    ASSERT_TRUE(sim::writeSession(o, *subject).ok());
    ASSERT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
  }
  // What the recordings allow, from the generator's own drop decisions (not from any pairer):
  // every master capture (truth.csv has one row each), and those whose subordinate survived.
  auto truth = eval::loadSamples(o.outDir + "/truth.csv");
  ASSERT_TRUE(truth.ok());
  const std::size_t masters = truth->size();
  std::size_t pairs = 0;
  for (std::size_t k = 0; k < masters; ++k)
    pairs +=
        sim::dropped(o.drops, o.randomDropProbability, o.seed, 1, 0.0, static_cast<std::int64_t>(k))
            ? 0
            : 1;
  ASSERT_LT(pairs, masters - 4) << "the session has drops";

  const std::string trackCsv = ::testing::TempDir() + "/nasion-hil-drops-track.csv";
  const std::string trackOut = ::testing::TempDir() + "/nasion-hil-drops-track.txt";
  ASSERT_EQ(waitExit(spawn(g_nasion + " track " + o.outDir + " --out " + trackCsv + " > " +
                           trackOut + " 2>&1")),
            0)
      << slurp(trackOut);
  const std::string runCsv = ::testing::TempDir() + "/nasion-hil-drops-run.csv";
  const std::string runOut = ::testing::TempDir() + "/nasion-hil-drops-run.txt";
  ASSERT_EQ(waitExit(spawn(g_nasion + " run --replay " + o.outDir +
                           " --fast --quiet --domain 69 --dds-config " + kConfig + " --poses-out " +
                           runCsv + " > " + runOut + " 2>&1")),
            0)
      << slurp(runOut);
  std::size_t trackRows = 0, trackPaired = 0, runRows = 0, unused = 0;
  countRows(slurp(trackCsv), trackRows, trackPaired);
  countRows(slurp(runCsv), runRows, unused);
  std::printf(
      "[ figure ] %zu masters, %zu with their subordinate (8 %% random drops): track %zu rows, "
      "%zu paired (says %ld); run %zu poses (says %ld)\n",
      masters, pairs, trackRows, trackPaired, pairsFormed(slurp(trackOut)), runRows,
      pairsFormed(slurp(runOut)));
  EXPECT_EQ(pairsFormed(slurp(trackOut)), static_cast<long>(pairs)) << slurp(trackOut);
  EXPECT_EQ(trackPaired, pairs);
  EXPECT_EQ(trackRows, masters) << "every master is tracked, alone when its partner is missing";
  EXPECT_EQ(pairsFormed(slurp(runOut)), static_cast<long>(pairs)) << slurp(runOut);
  EXPECT_EQ(runRows, masters);
}

TEST(HilRun, SigtermStopsTheApplianceWithinASecond) {
  const std::string dir = session();
  const std::string out = ::testing::TempDir() + "/nasion-hil-sigterm.txt";
  std::remove(out.c_str());  // a previous run's "[state] TRACKING" must not be read as this one's
  const pid_t run = spawn(g_nasion + " run --replay " + dir + " --quiet --domain 67 --dds-config " +
                          kConfig + " > " + out + " 2>&1");
  // Running, mid-session: once it tracks (a fixed wait could land in BOOT on a loaded machine,
  // where a stop waits for the step under way, e.g. the models' loading), and a little more.
  ASSERT_TRUE(waitForLine(out, "[state] TRACKING")) << slurp(out);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(kill(run, SIGTERM), 0);
  const int rc = waitExit(run);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ figure ] SIGTERM to exit: %.3f s\n", s);
  EXPECT_EQ(rc, 0);
  EXPECT_LT(s, 1.0);
  std::FILE* f = std::fopen(out.c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string text(4096, '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  EXPECT_NE(text.find("low at exit"), std::string::npos) << "the interlock is low when it stops:\n"
                                                         << text;
}

// A subject who keeps still: 4 s, looped without a jump.
const std::string& stillSession() {
  static const std::string dir = render(options("nasion-hil-run-still", sim::Preset::Still));
  return dir;
}

// What a process's death leaves on the lines, as another process (the relay, the stimulator)
// sees it.
struct Death {
  bool trackedHigh = false;       // the interlock was high before the signal
  double closedFraction = 0;      // of the interlock-high time, the relay model closed
  double maxGapMs = 0;            // the longest heartbeat half-period seen while running
  std::uint64_t edgesBefore = 0;  // heartbeat edges before the signal
  double relayOpenAfterMs = 0;    // the relay model's opening after the signal
  bool interlockHighAfter = false;
  double interlockLowAfterMs = -1;  // the interlock's fall after the signal (-1: it did not fall)
  bool signalled = false;           // the process ended by the signal (re-raised)
  int termSignal = 0;
  bool heartbeatAfterDeath = false;  // an edge after the process was reaped
};

// The relay of board/README.md: a retriggerable monostable of kRelayMs on the heartbeat line in
// series with the interlock. The stimulator is enabled while both hold.
constexpr double kRelayMs = 20.0;
constexpr double kFramePeriodMs = 1000.0 / 30.0;

Death killWhileTracking(int sig, int domain) {
  Death d;
  const std::string mirrorPath =
      ::testing::TempDir() + "/nasion-hil-gpio-" + std::to_string(sig) + ".mirror";
  std::remove(mirrorPath.c_str());
  const std::string out = ::testing::TempDir() + "/nasion-hil-kill-" + std::to_string(sig) + ".txt";
  const pid_t run =
      spawn("env " + std::string(hal::gpio::kSimMirrorEnv) + "=" + mirrorPath + " " + g_nasion +
            " run --replay " + stillSession() + " --loop --quiet --domain " +
            std::to_string(domain) + " --dds-config " + kConfig + " > " + out + " 2>&1");
  using hal::gpio::monotonicNs;
  const std::int64_t deadline = monotonicNs() + 30'000'000'000;
  std::optional<hal::gpio::SimMirror> mirror;
  hal::gpio::SimMirrorSlot *interlock = nullptr, *heartbeat = nullptr;
  while (monotonicNs() < deadline && (!interlock || !heartbeat)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    auto m = hal::gpio::SimMirror::open(mirrorPath);
    if (!m.ok()) continue;
    mirror.emplace(std::move(*m));
    interlock = mirror->slot("INTERLOCK");
    heartbeat = mirror->slot("HEARTBEAT");
  }
  if (!interlock || !heartbeat) {
    ::kill(run, SIGKILL);
    waitExit(run);
    ADD_FAILURE() << "no mirror of the lines at " << mirrorPath << ":\n" << slurp(out);
    return d;
  }
  // Sampled every 0.2 ms until the interlock has been high for 1.5 s: the relay model's state and
  // the heartbeat's half-periods (consecutive changes seen one at a time).
  std::int64_t highSince = 0, highNs = 0, closedNs = 0, prev = monotonicNs();
  std::uint64_t lastChanges = heartbeat->changes.load();
  std::int64_t lastChangedNs = heartbeat->changedNs.load();
  while (monotonicNs() < deadline) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    const std::int64_t now = monotonicNs();
    const bool high = interlock->level.load() != 0;
    const std::uint64_t changes = heartbeat->changes.load();
    const std::int64_t changedNs = heartbeat->changedNs.load();
    if (changes == lastChanges + 1 && lastChangedNs > 0 && high && highSince > 0)
      d.maxGapMs = std::max(d.maxGapMs, static_cast<double>(changedNs - lastChangedNs) * 1e-6);
    lastChanges = changes;
    lastChangedNs = changedNs;
    if (high) {
      if (highSince == 0) highSince = now;
      highNs += now - prev;
      if (static_cast<double>(now - changedNs) * 1e-6 < kRelayMs) closedNs += now - prev;
      if (now - highSince > 1'500'000'000) break;
    } else {
      highSince = 0;
    }
    prev = now;
  }
  d.trackedHigh = highSince > 0;
  d.closedFraction = highNs ? static_cast<double>(closedNs) / static_cast<double>(highNs) : 0;
  d.edgesBefore = heartbeat->changes.load();
  const std::int64_t killNs = monotonicNs();
  ::kill(run, sig);
  int status = 0;
  waitpid(run, &status, 0);
  d.signalled = WIFSIGNALED(status);
  d.termSignal = d.signalled ? WTERMSIG(status) : 0;
  const std::uint64_t changesAtDeath = heartbeat->changes.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  d.heartbeatAfterDeath = heartbeat->changes.load() != changesAtDeath;
  // The monostable opens kRelayMs after the last heartbeat edge, or at once when the line was left
  // low by a handler (a low line is not an edge; the relay times out all the same).
  d.relayOpenAfterMs = static_cast<double>(heartbeat->changedNs.load() - killNs) * 1e-6 + kRelayMs;
  d.interlockHighAfter = interlock->level.load() != 0;
  if (!d.interlockHighAfter && interlock->changedNs.load() >= killNs)
    d.interlockLowAfterMs = static_cast<double>(interlock->changedNs.load() - killNs) * 1e-6;
  std::printf(
      "[ figure ] signal %d while tracking: heartbeat edges before %llu, longest half-period "
      "%.1f ms, relay closed %.1f %% of the interlock-high time; after the signal: relay open "
      "after %.1f ms, interlock %s%s, ended by signal %d\n",
      sig, static_cast<unsigned long long>(d.edgesBefore), d.maxGapMs, 100.0 * d.closedFraction,
      d.relayOpenAfterMs, d.interlockHighAfter ? "still high (the line alone holds)" : "low",
      d.interlockLowAfterMs >= 0
          ? (" " + std::to_string(d.interlockLowAfterMs) + " ms after the signal").c_str()
          : "",
      d.termSignal);
  return d;
}

void expectRelayOpensWithinAFramePeriod(const Death& d) {
  EXPECT_TRUE(d.trackedHigh) << "the interlock never went high: nothing was tested";
  EXPECT_GT(d.edgesBefore, 100u) << "the heartbeat line was not driven";
  // Spurious openings are safe but would interrupt a session: a scheduler's hiccup, not more.
  EXPECT_GT(d.closedFraction, 0.95);
  EXPECT_FALSE(d.heartbeatAfterDeath);
  EXPECT_LE(d.relayOpenAfterMs, kFramePeriodMs);
}

TEST(HilRun, AKilledApplianceStopsTheHeartbeatSoTheRelayOpensWithinAFramePeriod) {
  const Death d = killWhileTracking(SIGKILL, 71);
  expectRelayOpensWithinAFramePeriod(d);
  EXPECT_EQ(d.termSignal, SIGKILL);
  // No handler runs on SIGKILL: the line stays where it was, which is why the relay is there.
  EXPECT_TRUE(d.interlockHighAfter);
}

TEST(HilRun, ACrashDrivesTheInterlockLowBeforeTheProcessDies) {
  for (const int sig : {SIGSEGV, SIGABRT, SIGBUS}) {
    SCOPED_TRACE(sig);
    const Death d = killWhileTracking(sig, 72);
    expectRelayOpensWithinAFramePeriod(d);
    EXPECT_EQ(d.termSignal, sig) << "the fail-safe handler re-raises the signal";
    EXPECT_FALSE(d.interlockHighAfter);
    EXPECT_GE(d.interlockLowAfterMs, 0.0);
    EXPECT_LT(d.interlockLowAfterMs, kFramePeriodMs);
  }
}

// The box of a clinic (gpio.interlock.target_check: operator) on a session, looped,
// its simulated lines watched through the mirror; the operator's console is `nasion command`
// in another process.
struct OperatorBox {
  OperatorBox(const std::string& dir, bool allowUnauthenticated, int ddsDomain)
      : domain(ddsDomain) {
    const std::string tag =
        std::string(allowUnauthenticated ? "open" : "closed") + std::to_string(domain);
    mirrorPath = ::testing::TempDir() + "/nasion-hil-operator-" + tag + ".mirror";
    out = ::testing::TempDir() + "/nasion-hil-operator-" + tag + ".txt";
    const std::string yaml = ::testing::TempDir() + "/nasion-hil-operator-" + tag + ".yaml";
    std::remove(mirrorPath.c_str());
    std::remove(out.c_str());
    if (std::FILE* f = std::fopen(yaml.c_str(), "w")) {
      std::fprintf(f,
                   "board: loopback\nsource:\n  replay: %s\ngpio:\n  backend: sim\n"
                   "  interlock:\n    target_check: operator\ndds:\n"
                   "  allow_unauthenticated_commands: %s\n",
                   dir.c_str(), allowUnauthenticated ? "true" : "false");
      std::fclose(f);
    }
    pid = spawn("env " + std::string(hal::gpio::kSimMirrorEnv) + "=" + mirrorPath + " " + g_nasion +
                " run --config " + yaml + " --loop --quiet --domain " + std::to_string(domain) +
                " --dds-config " + kConfig + " > " + out + " 2>&1");
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < end && interlock == nullptr) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      auto m = hal::gpio::SimMirror::open(mirrorPath);
      if (!m.ok()) continue;
      mirror.emplace(std::move(*m));
      interlock = mirror->slot("INTERLOCK");
    }
    tracking = waitForLine(out, "[state] TRACKING");
  }
  ~OperatorBox() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      waitExit(pid);
    }
  }
  bool high() const { return interlock->level.load() != 0; }
  // Polls the line every 0.2 ms for up to `s` seconds: the seconds until it reads `level`, or -1.
  double until(bool level, double s) const {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < s) {
      if (high() == level)
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return -1;
  }
  // The fraction of `s` seconds (polled every 0.2 ms) the line was high.
  double highFraction(double s) const {
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t n = 0, h = 0;
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < s) {
      ++n;
      h += high() ? 1 : 0;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    return n ? static_cast<double>(h) / static_cast<double>(n) : 0.0;
  }
  // The interlock's changes over `s` seconds.
  std::uint64_t changesOver(double s) const {
    const std::uint64_t c0 = interlock->changes.load();
    std::this_thread::sleep_for(std::chrono::duration<double>(s));
    return interlock->changes.load() - c0;
  }
  int command(const std::string& args) const {
    return waitExit(spawn(g_nasion + " command " + args + " --domain " + std::to_string(domain) +
                          " --config " + kConfig + " --timeout-s 10 > /dev/null 2>&1"));
  }
  // SIGTERM (an orderly end, with its summary) and the summary's text.
  std::string stop() {
    ::kill(pid, SIGTERM);
    waitExit(pid);
    pid = -1;
    return slurp(out);
  }

  int domain;
  pid_t pid = -1;
  std::string mirrorPath, out;
  std::optional<hal::gpio::SimMirror> mirror;
  hal::gpio::SimMirrorSlot* interlock = nullptr;
  bool tracking = false;  // booted and tracking (its output said so within 30 s)
};

TEST(HilRun, TheOperatorsConfirmationHoldsTheInterlockHighWhileTheHeadIsStill) {
  OperatorBox box(stillSession(), true, 73);
  ASSERT_NE(box.interlock, nullptr) << slurp(box.out);
  ASSERT_TRUE(box.tracking) << slurp(box.out);
  EXPECT_EQ(box.changesOver(1.0), 0u) << "tracked and still, but nobody confirmed: low";
  EXPECT_FALSE(box.high());
  ASSERT_EQ(box.command("confirm"), 0);  // the configured limits, 3 mm and 2 deg
  const double rise = box.until(true, 2.0);
  EXPECT_GE(rise, 0.0) << "confirmed on nasion/command, tracked and still: high";
  // It holds while the head keeps still; a pose that comes late (over 1.5 frame periods) or is
  // not fully tracked drops it for that moment, and the next good one raises it again.
  const double held = box.highFraction(1.0);
  EXPECT_GT(held, 0.9) << "and it holds while the head keeps still";
  ASSERT_EQ(box.command("release"), 0);
  const double fall = box.until(false, 1.0);
  EXPECT_GE(fall, 0.0) << "released: low";
  EXPECT_EQ(box.changesOver(1.0), 0u) << "released: stays low";
  const std::string summary = box.stop();
  std::printf(
      "[ figure ] operator mode, still head: high %.3f s after `nasion command confirm` "
      "returned, then high %.1f %% of a second, low %.3f s after `release`\n",
      rise, 100.0 * held, fall);
  EXPECT_NE(summary.find("1 confirmations (0 without a valid pose, not taken); nasion/command: 2 "
                         "accepted, 0 refused"),
            std::string::npos)
      << summary;
}

// A moving subject long enough that the test's two confirmations come before the loop's seam
// (the random 4 s session's seam is a jump of the head: the box loses it and acquires again, and
// a confirmation that lands there raised nothing within 2 s on a loaded machine).
const std::string& movingSession() {
  static const std::string dir = render([] {
    sim::SessionOptions o = options("nasion-hil-run-moving", sim::Preset::Random);
    o.durationS = 12.0;
    return o;
  }());
  return dir;
}

TEST(HilRun, AHeadThatMovesPastTheLimitSpendsTheConfirmation) {
  OperatorBox box(movingSession(), true, 75);
  ASSERT_NE(box.interlock, nullptr) << slurp(box.out);
  ASSERT_TRUE(box.tracking) << slurp(box.out);
  ASSERT_EQ(box.command("confirm --max-motion-mm 3 --max-motion-deg 2"), 0);
  const double rise = box.until(true, 2.0);
  EXPECT_GE(rise, 0.0) << "confirmed while tracked: high";
  // The random motion passes 3 mm within a second or two; the line falls and stays low, even
  // where the head comes back, until a new confirmation.
  const double moved = box.until(false, 8.0);
  EXPECT_GE(moved, 0.0) << "the head moved past 3 mm / 2 deg: low";
  const std::uint64_t after = box.changesOver(2.0);
  EXPECT_EQ(after, 0u) << "spent: no rise without a new confirmation";
  ASSERT_EQ(box.command("confirm --max-motion-mm 3 --max-motion-deg 2"), 0);
  const double again = box.until(true, 2.0);
  EXPECT_GE(again, 0.0) << "a new confirmation raises it again";
  const std::string summary = box.stop();
  std::printf(
      "[ figure ] operator mode, moving head: high %.3f s after the confirm, the 3 mm / 2 deg "
      "limit passed %.2f s later, %llu changes in the 2 s after, high again %.3f s after a new "
      "confirm\n",
      rise, moved, static_cast<unsigned long long>(after), again);
  EXPECT_NE(summary.find("2 confirmations (0 without a valid pose, not taken); nasion/command: 2 "
                         "accepted, 0 refused"),
            std::string::npos)
      << summary;
}

TEST(HilRun, AnUnauthenticatedCommandChangesNothing) {
  OperatorBox box(stillSession(), false, 74);  // security off, unauthenticated commands not allowed
  ASSERT_NE(box.interlock, nullptr) << slurp(box.out);
  ASSERT_TRUE(box.tracking) << slurp(box.out);
  ASSERT_EQ(box.command("confirm --max-motion-mm 50 --max-motion-deg 45"), 0)
      << "delivered and acknowledged by DDS: refused by the box's policy";
  EXPECT_LT(box.until(true, 2.0), 0.0) << "a command nobody authenticated raised the interlock";
  const std::string summary = box.stop();
  EXPECT_NE(summary.find("nasion/command: 0 accepted, 1 refused"), std::string::npos) << summary;
}

}  // namespace
}  // namespace nasion

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 2) {
    std::fprintf(stderr, "usage: test_run NASION_BINARY\n");
    return 2;
  }
  nasion::g_nasion = argv[1];
  return RUN_ALL_TESTS();
}
