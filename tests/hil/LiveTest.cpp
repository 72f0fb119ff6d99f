// hil: `nasion run --config LIVE.yaml` on a live rig, the two Azure Kinects being
// tests/k4a_double's libk4a_double.so over a synthetic session (NASION_K4A_LIBRARY): the appliance
// opens both by serial, starts the subordinate before the master, tracks at the devices' pace,
// and its poses match the session's truth. Without libk4a the same configuration exits 2.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion {
namespace {

std::string g_nasion, g_double;
const std::string kDds = std::string(NASION_SOURCE_DIR) + "/board/loopback/cyclonedds.xml";

std::string readText(const std::string& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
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

int run(const std::string& cmd) {
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

struct Live {
  std::string dir, config, master, subordinate;
};

const Live& live() {
  static const Live l = [] {
    Live x;
    auto det = landmarks::Detector::create();
    auto subject = sim::makeSubject(sim::defaultAssets(), 4, **det);
    EXPECT_TRUE(subject.ok());
    sim::SessionOptions o;
    o.outDir = ::testing::TempDir() + "/nasion-hil-live";
    o.color = core::ColorResolution::R720p;
    o.preset = sim::Preset::Random;
    o.durationS = 3.5;
    EXPECT_TRUE(sim::writeSession(o, *subject).ok());
    EXPECT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
    x.dir = o.outDir;
    // The serials and modes a technician would read off the devices (`nasion inspect`).
    auto m = hal::RecordedSource::open(x.dir + "/master.mkv");
    auto s = hal::RecordedSource::open(x.dir + "/subordinate.mkv");
    EXPECT_TRUE(m.ok() && s.ok());
    x.master = (*m)->info().device.serial;
    x.subordinate = (*s)->info().device.serial;
    const char* depth[] = {"nfov-2x2binned", "nfov-unbinned", "wfov-2x2binned", "wfov-unbinned",
                           "passive-ir"};
    x.config = x.dir + "/live.yaml";
    std::ofstream(x.config) << "board: loopback\nsource:\n  master_serial: \"" << x.master
                            << "\"\n  subordinate_serial: \"" << x.subordinate
                            << "\"\n  color_resolution: 720p\n  depth_mode: "
                            << depth[static_cast<int>((*m)->info().config.depthMode)]
                            << "\n  fps: 30\n  subordinate_delay_us: "
                            << (*s)->info().config.subordinateDelayOffMasterUs
                            << "\n  duration_s: 3.0\n"
                            << "calibration:\n  rig: " << x.dir << "/rig.json\nphm: " << x.dir
                            << "/subject.phm\n"
                            << "gpio:\n  backend: sim\noutput:\n  live_view: false\n";
    return x;
  }();
  return l;
}

TEST(HilLive, TwoDevicesThroughLibk4aTrackAtTheirPaceAndMatchTheTruth) {
  const Live& l = live();
  const std::string poses = l.dir + "/live-poses.csv";
  const std::string log = l.dir + "/double.log";
  std::remove(log.c_str());
  const std::string out = l.dir + "/live-run.txt";
  const std::string echoOut = l.dir + "/live-echo.jsonl";
  const pid_t echo =
      spawn(g_nasion + " echo device_status head_model --json --count 4 " +
            "--timeout-s 30 --domain 69 --config " + kDds + " > " + echoOut + " 2>/dev/null");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const int code = run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir +
                       " K4A_DOUBLE_LOG=" + log + " " + g_nasion + " run --config " + l.config +
                       " --quiet --domain 69 --dds-config " + kDds + " --poses-out " + poses +
                       " > " + out + " 2>&1");
  ASSERT_EQ(code, 0) << readText(out);
  // The SDK's rule for wired sync: the subordinate's cameras start before the master's.
  const std::string events = readText(log);
  const std::size_t sub = events.find("start " + l.subordinate + " SUBORDINATE");
  const std::size_t master = events.find("start " + l.master + " MASTER");
  ASSERT_NE(sub, std::string::npos) << events;
  ASSERT_NE(master, std::string::npos) << events;
  EXPECT_LT(sub, master) << events;

  auto est = eval::loadSamples(poses);
  auto truth = eval::loadSamples(l.dir + "/truth.csv");
  ASSERT_TRUE(est.ok() && truth.ok());
  const eval::Report r = eval::compare(*est, *truth);
  std::printf(
      "[ figure ] nasion run, live through libk4a_double (720p, 3 s): %zu poses, translation "
      "RMSD %.3f mm, rotation %.3f deg, failures %.2f %%\n",
      est->size(), r.overall.translationRmsdMm, r.overall.rotationRmsdDeg,
      r.overall.failureRatePct);
  EXPECT_GE(est->size(), 80u);  // 90 captures in 3 s; a few may go to the newest-pair policy
  EXPECT_LT(r.overall.translationRmsdMm, 1.5);
  EXPECT_LT(r.overall.rotationRmsdDeg, 0.8);
  EXPECT_LT(r.overall.failureRatePct, 2.0);

  // What the box said about itself: the head model at start, then DeviceStatus at 1 Hz with
  // what was measured (the double delivers 30 fps per device).
  EXPECT_EQ(waitExit(echo), 0) << readText(echoOut);
  std::istringstream lines(readText(echoOut));
  std::string line;
  int models = 0, measured = 0;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) continue;
    if (j.value("topic", "") == "head_model") {
      ++models;
      EXPECT_FALSE(j["points"].empty()) << line;
    }
    if (j.value("topic", "") != "device_status" || j["cpu_percent"].get<double>() <= 0) continue;
    ++measured;  // a 1 Hz status (the first ones, before a second has passed, measure nothing)
    for (const auto& c : j["cameras"]) {
      EXPECT_TRUE(c["connected"].get<bool>()) << line;
      EXPECT_GT(c["fps"].get<double>(), 24.0) << line;
      EXPECT_LT(c["fps"].get<double>(), 36.0) << line;
    }
    EXPECT_EQ(j["cameras"][0]["serial"], l.master) << line;
    EXPECT_EQ(j["sync"], "OK") << line;
    EXPECT_GT(j["latency_p50_ms"].get<double>(), 0.0) << line;
    EXPECT_GE(j["latency_p99_ms"].get<double>(), j["latency_p50_ms"].get<double>()) << line;
  }
  EXPECT_EQ(models, 1);
  EXPECT_GE(measured, 1) << readText(echoOut);
}

TEST(HilLive, WithoutLibk4aALiveConfigurationSaysSoAndExits2) {
  const Live& l = live();
  const std::string out = l.dir + "/live-nolib.txt";
  EXPECT_EQ(run("NASION_K4A_LIBRARY=/nonexistent/libk4a.so.1.4 " + g_nasion + " run --config " +
                l.config + " --quiet > " + out + " 2>&1"),
            2);
  const std::string text = readText(out);
  EXPECT_NE(text.find("live cameras are not available"), std::string::npos) << text;
  EXPECT_NE(text.find("/nonexistent/libk4a.so.1.4"), std::string::npos) << text;
}

}  // namespace
}  // namespace nasion

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 3) {
    std::fprintf(stderr, "usage: test_live NASION_BINARY LIBK4A_DOUBLE\n");
    return 2;
  }
  nasion::g_nasion = argv[1];
  nasion::g_double = argv[2];
  return RUN_ALL_TESTS();
}
