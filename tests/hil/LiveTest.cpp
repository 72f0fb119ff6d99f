// hil: `nasion run --config LIVE.yaml` on a live rig, the two Azure Kinects being
// tests/k4a_double's libk4a_double.so over a synthetic session (NASION_K4A_LIBRARY): the appliance
// opens both by serial, starts the subordinate before the master, tracks at the devices' pace,
// and its poses match the session's truth. Without libk4a the same configuration exits 2.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "nasion/hal/camera/TriggerTrack.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/hal/gpio/SimMirror.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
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
  hal::DeviceInfo masterInfo, subordinateInfo;
  std::int64_t firstUs = 0;  // the master recording's first capture: the double's time 0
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
    o.triggerTimesS = {0.7, 1.3, 1.9, 2.5};  // for `run --record` of a replay (a live run has none)
    EXPECT_TRUE(sim::writeSession(o, *subject).ok());
    EXPECT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());
    x.dir = o.outDir;
    // The serials and modes a technician would read off the devices (`nasion inspect`).
    auto m = hal::RecordedSource::open(x.dir + "/master.mkv");
    auto s = hal::RecordedSource::open(x.dir + "/subordinate.mkv");
    EXPECT_TRUE(m.ok() && s.ok());
    x.master = (*m)->info().device.serial;
    x.subordinate = (*s)->info().device.serial;
    x.masterInfo = (*m)->info().device;
    x.subordinateInfo = (*s)->info().device;
    hal::PooledCapture first;
    EXPECT_EQ((*m)->next(first), hal::ReadStatus::Ok);
    x.firstUs = first.capture.deviceTimestampUs;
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
      spawn(g_nasion + " echo device_status head_model ros_diagnostics --json --timeout-s 60 " +
            "--domain 69 --config " + kDds + " > " + echoOut + " 2>/dev/null");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const int code = run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir +
                       " K4A_DOUBLE_TEMPERATURE_C=31.5 K4A_DOUBLE_LOG=" + log + " " + g_nasion +
                       " run --config " + l.config + " --quiet --domain 69 --dds-config " + kDds +
                       " --poses-out " + poses + " > " + out + " 2>&1");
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
  // what was measured (the double delivers 30 fps per device). The echo runs until the run ended
  // (a count would race the run's last 1 Hz status) and ends cleanly at SIGINT.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(echo, SIGINT);
  EXPECT_EQ(waitExit(echo), 0) << readText(echoOut);
  std::istringstream lines(readText(echoOut));
  std::string line;
  int models = 0, measured = 0, diagnosticsOk = 0;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) continue;
    if (j.value("topic", "") == "ros_diagnostics") {
      // The ROS mirror of DeviceStatus: the pipeline and one status per camera, by serial.
      ASSERT_EQ(j["status"].size(), 3u) << line;
      EXPECT_EQ(j["status"][0]["name"], "nasion: pipeline") << line;
      EXPECT_EQ(j["status"][1]["hardware_id"], l.master) << line;
      EXPECT_EQ(j["status"][2]["hardware_id"], l.subordinate) << line;
      EXPECT_EQ(j["status"][1]["values"]["color_firmware"], l.masterInfo.colorFirmware) << line;
      EXPECT_GT(j["stamp"]["sec"].get<long>(), 1'700'000'000L) << "wall clock: " << line;
      if (j["status"][0]["level"] == 0 && j["status"][1]["level"] == 0 &&
          j["status"][2]["level"] == 0)
        ++diagnosticsOk;  // TRACKING, both cameras delivering with their sync cables
      continue;
    }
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
    // The devices' own facts, as libk4a (the double: the recordings') reports them.
    EXPECT_EQ(j["cameras"][0]["color_firmware"], l.masterInfo.colorFirmware) << line;
    EXPECT_EQ(j["cameras"][1]["depth_firmware"], l.subordinateInfo.depthFirmware) << line;
    EXPECT_TRUE(j["cameras"][0]["sync_jacks_known"].get<bool>()) << line;
    EXPECT_TRUE(j["cameras"][0]["sync_out_cable"].get<bool>()) << line;
    EXPECT_FALSE(j["cameras"][0]["sync_in_cable"].get<bool>()) << line;
    EXPECT_TRUE(j["cameras"][1]["sync_in_cable"].get<bool>()) << line;
    EXPECT_EQ(j["cameras"][1]["losses"], 0) << line;
    EXPECT_DOUBLE_EQ(j["cameras"][0]["temperature_c"].get<double>(), 31.5) << line;
    EXPECT_DOUBLE_EQ(j["cameras"][1]["temperature_c"].get<double>(), 32.5) << line;
    EXPECT_GT(j["latency_p50_ms"].get<double>(), 0.0) << line;
    EXPECT_GE(j["latency_p99_ms"].get<double>(), j["latency_p50_ms"].get<double>()) << line;
  }
  EXPECT_EQ(models, 1);
  EXPECT_GE(measured, 1) << readText(echoOut);
  EXPECT_GE(diagnosticsOk, 1) << readText(echoOut);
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

// One row of `--poses-out`: device time since the double's time 0, the state, valid.
struct Row {
  double tS;
  std::string state;
  bool valid;
};

std::vector<Row> readRows(const std::string& path, std::int64_t firstUs) {
  std::vector<Row> rows;
  std::istringstream in(readText(path));
  std::string line;
  std::getline(in, line);  // header: t_us,seq,valid,status,tx,ty,tz,qw,qx,qy,qz,state,latency_ms
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    if (f.size() < 13) continue;
    rows.push_back({static_cast<double>(std::stoll(f[0]) - firstUs) * 1e-6, f[11], f[2] == "1"});
  }
  return rows;
}

TEST(HilLive, TheSubordinateUnpluggedAndReplugged) {
  const Live& l = live();
  const std::string poses = l.dir + "/hotplug-poses.csv";
  const std::string log = l.dir + "/hotplug-double.log";
  const std::string out = l.dir + "/hotplug-run.txt";
  const std::string echoOut = l.dir + "/hotplug-echo.jsonl";
  std::remove(log.c_str());
  constexpr double kUnplugS = 0.8, kReplugS = 2.0;
  const pid_t echo =
      spawn(g_nasion + " echo device_status ros_diagnostics --json --timeout-s 60 --domain 68 " +
            "--config " + kDds + " > " + echoOut + " 2>/dev/null");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  const int code =
      run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir +
          " K4A_DOUBLE_FAULTS=unplug:subordinate:0.8:1.2 K4A_DOUBLE_LOG=" + log + " " + g_nasion +
          " run --config " + l.config + " --quiet --domain 68 --dds-config " + kDds +
          " --poses-out " + poses + " > " + out + " 2>&1");
  ASSERT_EQ(code, 0) << readText(out);
  // The double's log: the handle closed at the loss, the device opened and restarted after.
  const std::string events = readText(log);
  const std::size_t unplug = events.find("unplug " + l.subordinate);
  ASSERT_NE(unplug, std::string::npos) << events;
  const std::size_t closed = events.find("close " + l.subordinate, unplug);
  ASSERT_NE(closed, std::string::npos) << events;
  EXPECT_NE(events.find("start " + l.subordinate + " SUBORDINATE", closed), std::string::npos)
      << events;
  EXPECT_EQ(events.find("stop " + l.master), events.rfind("stop " + l.master))
      << "the master is not restarted for its subordinate: " << events;

  const std::vector<Row> rows = readRows(poses, l.firstUs);
  ASSERT_GT(rows.size(), 60u) << readText(out);
  double degradedS = -1, backS = -1;
  int trackingWhileAway = 0, validWhileAway = 0;
  for (const Row& r : rows) {
    if (degradedS < 0 && r.tS >= kUnplugS - 0.001 && r.state == "DEGRADED") degradedS = r.tS;
    if (r.tS > kUnplugS + 0.034 && r.tS < kReplugS) {
      trackingWhileAway += r.state == "TRACKING";
      validWhileAway += r.valid;
    }
    if (backS < 0 && r.tS >= kReplugS && r.state == "TRACKING") backS = r.tS;
  }
  std::printf(
      "[ figure ] live hotplug through libk4a_double: subordinate unplugged %.1f-%.1f s: "
      "DEGRADED from the capture at %.3f s (%.1f ms after), TRACKING again at %.3f s (%.0f ms "
      "after the replug); %d valid poses (master alone) while away\n",
      kUnplugS, kReplugS, degradedS, (degradedS - kUnplugS) * 1e3, backS, (backS - kReplugS) * 1e3,
      validWhileAway);
  ASSERT_GT(degradedS, 0) << readText(out);
  EXPECT_LE(degradedS - kUnplugS, 0.034) << "DEGRADED within one frame period";
  EXPECT_EQ(trackingWhileAway, 0);
  EXPECT_GT(validWhileAway, 20) << "the master alone keeps tracking (degraded)";
  ASSERT_GT(backS, 0) << readText(out);
  EXPECT_LE(backS - kReplugS, 2.0) << "TRACKING again within 2 s of the replug";

  // DeviceStatus: which camera, and why, while it was away; its loss and reopen counted after.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(echo, SIGINT);
  EXPECT_EQ(waitExit(echo), 0) << readText(echoOut);
  std::istringstream lines(readText(echoOut));
  std::string line;
  int away = 0, reopened = 0, diagnosticsError = 0;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded()) continue;
    if (j.value("topic", "") == "ros_diagnostics" && j["status"].size() == 3 &&
        j["status"][2]["level"] == 2) {
      ++diagnosticsError;  // the subordinate camera: ERROR while lost
      EXPECT_EQ(j["status"][2]["values"]["connected"], "false") << line;
    }
    if (j.value("topic", "") != "device_status") continue;
    const auto& sub = j["cameras"][1];
    if (!sub["connected"].get<bool>()) {
      ++away;
      EXPECT_NE(j["reason"].get<std::string>().find("subordinate " + l.subordinate + " lost"),
                std::string::npos)
          << line;
      EXPECT_TRUE(j["cameras"][0]["connected"].get<bool>()) << line;
    }
    if (sub["reopens"] == 1 && sub["connected"].get<bool>()) {
      ++reopened;
      EXPECT_EQ(sub["losses"], 1) << line;
    }
  }
  EXPECT_GE(away, 1) << readText(echoOut);
  EXPECT_GE(reopened, 1) << readText(echoOut);
  EXPECT_GE(diagnosticsError, 1) << readText(echoOut);
}

// The subordinate's clock jumps while tracking (a device's timestamp reset, as firmware does after
// a hiccup): by 7.5 frame periods, so no capture lines up; and by exactly 2 frames, so device time
// lines up captures of two moments 67 ms apart. Both devices still expose on the master's pulse,
// so their captures keep arriving together: the pairing refuses what did not arrive together,
// goes on with the master alone (DEGRADED), and re-synchronises on the new offset a second later.
TEST(HilLive, TheSubordinatesClockJumpsAndThePairingResynchronises) {
  const Live& l = live();
  constexpr double kJumpS = 0.8;
  for (const long jumpUs : {250'000L, 66'667L}) {
    const std::string tag = "jump-" + std::to_string(jumpUs);
    const std::string poses = l.dir + "/" + tag + "-poses.csv";
    const std::string out = l.dir + "/" + tag + "-run.txt";
    const int code = run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir +
                         " K4A_DOUBLE_FAULTS=jump:subordinate:" + std::to_string(kJumpS) + ":" +
                         std::to_string(jumpUs) + " " + g_nasion + " run --config " + l.config +
                         " --quiet --domain 70 --dds-config " + kDds + " --poses-out " + poses +
                         " > " + out + " 2>&1");
    ASSERT_EQ(code, 0) << readText(out);
    const std::string report = readText(out);
    EXPECT_NE(report.find("clock re-synchronised 1x"), std::string::npos) << report;
    const std::vector<Row> rows = readRows(poses, l.firstUs);
    ASSERT_GT(rows.size(), 60u) << report;
    double degradedS = -1, backS = -1;
    for (const Row& r : rows) {
      if (degradedS < 0 && r.tS >= kJumpS - 0.001 && r.state == "DEGRADED") degradedS = r.tS;
      if (backS < 0 && degradedS > 0 && r.state == "TRACKING") backS = r.tS;
    }
    auto est = eval::loadSamples(poses);
    auto truth = eval::loadSamples(l.dir + "/truth.csv");
    ASSERT_TRUE(est.ok() && truth.ok());
    const eval::Report r = eval::compare(*est, *truth);
    std::printf(
        "[ figure ] live, the subordinate's clock jumps %+ld us at %.1f s: DEGRADED from %.3f s, "
        "TRACKING again at %.3f s (%.2f s after the jump); %zu poses, translation RMSD %.3f mm, "
        "rotation %.3f deg, failures %.2f %%\n",
        jumpUs, kJumpS, degradedS, backS, backS - kJumpS, est->size(), r.overall.translationRmsdMm,
        r.overall.rotationRmsdDeg, r.overall.failureRatePct);
    ASSERT_GT(degradedS, 0) << report;
    EXPECT_LE(degradedS - kJumpS, 0.034) << "the master alone from the jump on";
    ASSERT_GT(backS, 0) << report;
    EXPECT_LE(backS - kJumpS, 1.6) << "re-synchronised about a second after the jump";
    EXPECT_LT(r.overall.translationRmsdMm, 1.5) << "no pair of two moments was fused";
    EXPECT_LT(r.overall.rotationRmsdDeg, 0.8);
    EXPECT_LT(r.overall.failureRatePct, 2.0);
  }
}

// The master unplugged while tracking: the interlock (watched through the simulated lines'
// mirror) goes low within one frame period of the unplug; the master is restarted and the
// interlock is high again once the box tracks.
TEST(HilLive, TheMasterUnpluggedDropsTheInterlockWithinAFramePeriod) {
  const Live& l = live();
  const std::string log = l.dir + "/master-double.log";
  const std::string out = l.dir + "/master-run.txt";
  const std::string poses = l.dir + "/master-poses.csv";
  const std::string mirrorPath = l.dir + "/master-gpio.mirror";
  std::remove(log.c_str());
  std::remove(mirrorPath.c_str());
  // The interlock high on tracking alone (the clinical default waits for the operator's confirm),
  // and kept high while this session's head moves (it would be spent past 3 mm / 2 deg).
  std::string yaml = readText(l.config);
  const std::string gpio = "gpio:\n  backend: sim\n";
  ASSERT_NE(yaml.find(gpio), std::string::npos) << yaml;
  yaml.replace(yaml.find(gpio), gpio.size(),
               gpio +
                   "  interlock:\n    target_check: on-tracking\n    max_motion_mm: 50\n"
                   "    max_motion_deg: 45\n");
  const std::string config = l.dir + "/master-unplug.yaml";
  std::ofstream(config) << yaml;
  constexpr double kUnplugS = 1.2, kAwayS = 0.8, kFramePeriodMs = 1000.0 / 30.0;
  const pid_t box = spawn("env NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir +
                          " K4A_DOUBLE_FAULTS=unplug:master:" + std::to_string(kUnplugS) + ":" +
                          std::to_string(kAwayS) + " K4A_DOUBLE_LOG=" + log + " " +
                          hal::gpio::kSimMirrorEnv + "=" + mirrorPath + " " + g_nasion +
                          " run --config " + config + " --quiet --domain 67 --dds-config " + kDds +
                          " --poses-out " + poses + " > " + out + " 2>&1");
  // The interlock's changes, as the box wrote them (level, CLOCK_MONOTONIC), sampled every
  // 0.2 ms until the box has exited.
  std::vector<std::pair<bool, std::int64_t>> changes;
  std::optional<hal::gpio::SimMirror> mirror;
  hal::gpio::SimMirrorSlot* interlock = nullptr;
  std::uint64_t seen = 0;
  int status = 0;
  while (waitpid(box, &status, WNOHANG) == 0) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    if (interlock == nullptr) {
      auto m = hal::gpio::SimMirror::open(mirrorPath);
      if (!m.ok()) continue;
      mirror.emplace(std::move(*m));
      interlock = mirror->slot("INTERLOCK");
      continue;
    }
    if (const std::uint64_t c = interlock->changes.load(); c != seen) {
      seen = c;
      changes.emplace_back(interlock->level.load() != 0, interlock->changedNs.load());
    }
  }
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << readText(out);
  ASSERT_NE(interlock, nullptr) << "no mirror of the lines at " << mirrorPath;
  const std::string events = readText(log);
  const std::size_t at = events.find("unplug " + l.master + " from_ns=");
  ASSERT_NE(at, std::string::npos) << events;
  const std::int64_t unplugNs =
      std::stoll(events.substr(at + ("unplug " + l.master + " from_ns=").size()));
  bool highBefore = false;
  double lowAfterMs = -1, highAgainAfterMs = -1;
  for (const auto& [high, ns] : changes) {
    if (ns < unplugNs) highBefore = high;
    if (ns >= unplugNs && !high && lowAfterMs < 0)
      lowAfterMs = static_cast<double>(ns - unplugNs) * 1e-6;
    if (lowAfterMs >= 0 && high && highAgainAfterMs < 0)
      highAgainAfterMs = static_cast<double>(ns - unplugNs) * 1e-6;
  }
  // The restart: the master found again and started in its role (the subordinate stayed started,
  // waiting for the master's pulses: hal/camera/k4a K4aSource.hpp).
  const std::size_t master = events.find("start " + l.master + " MASTER", at);
  std::printf(
      "[ figure ] live master unplugged %.1f-%.1f s through libk4a_double: interlock low %.1f ms "
      "after the unplug (a frame period is %.1f ms), high again %.0f ms after it (%.0f ms after "
      "the "
      "replug); %zu interlock changes\n",
      kUnplugS, kUnplugS + kAwayS, lowAfterMs, kFramePeriodMs, highAgainAfterMs,
      highAgainAfterMs - kAwayS * 1e3, changes.size());
  std::string timeline;
  for (const auto& [high, ns] : changes)
    timeline += (high ? " high at " : " low at ") +
                std::to_string(static_cast<double>(ns - unplugNs) * 1e-6) + " ms;";
  ASSERT_TRUE(highBefore) << "the interlock was not high when the master went: nothing was tested"
                          << timeline;
  ASSERT_GE(lowAfterMs, 0) << readText(out);
  EXPECT_LE(lowAfterMs, kFramePeriodMs) << timeline << "\n" << readText(out);
  EXPECT_NE(master, std::string::npos) << events;
  EXPECT_GT(highAgainAfterMs, kAwayS * 1e3) << "high again only once the master is back";
}

TEST(HilLive, NasionDevicesListsTheDoublesDevicesAndNone) {
  const Live& l = live();
  const std::string out = l.dir + "/devices.json";
  ASSERT_EQ(run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir + " " + g_nasion +
                " devices --json > " + out + " 2>/dev/null"),
            0)
      << readText(out);
  const nlohmann::json j = nlohmann::json::parse(readText(out), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << readText(out);
  ASSERT_TRUE(j["k4a"]["available"].get<bool>()) << j.dump();
  ASSERT_EQ(j["k4a"]["devices"].size(), 2u) << j.dump();
  const auto& m = j["k4a"]["devices"][0];
  const auto& s = j["k4a"]["devices"][1];
  EXPECT_EQ(m["serial"], l.master);
  EXPECT_EQ(m["color_firmware"], l.masterInfo.colorFirmware);
  EXPECT_EQ(m["depth_firmware"], l.masterInfo.depthFirmware);
  EXPECT_EQ(m["suggested_role"], "master");
  EXPECT_EQ(s["serial"], l.subordinate);
  EXPECT_TRUE(s["sync_in_cable"].get<bool>());
  EXPECT_EQ(s["suggested_role"], "subordinate");
  // The text says what to put in the configuration.
  const std::string text = l.dir + "/devices.txt";
  ASSERT_EQ(run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir + " " + g_nasion +
                " devices > " + text + " 2>/dev/null"),
            0);
  EXPECT_NE(readText(text).find("master_serial: \"" + l.master + "\""), std::string::npos)
      << readText(text);
  // No device attached (the double over an empty directory): none, exit 0.
  const std::string empty = l.dir + "/no-devices";
  std::filesystem::create_directories(empty);
  ASSERT_EQ(run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + empty + " " + g_nasion +
                " devices > " + text + " 2>/dev/null"),
            0);
  EXPECT_NE(readText(text).find("libk4a: no Azure Kinect attached"), std::string::npos)
      << readText(text);
  // No libk4a: exit 2, saying why; the USB part still runs.
  ASSERT_EQ(run("NASION_K4A_LIBRARY=/nonexistent/libk4a.so.1.4 " + g_nasion + " devices --json > " +
                out + " 2>/dev/null"),
            2);
  const nlohmann::json n = nlohmann::json::parse(readText(out), nullptr, false);
  ASSERT_FALSE(n.is_discarded()) << readText(out);
  EXPECT_FALSE(n["k4a"]["available"].get<bool>());
  EXPECT_NE(n["k4a"]["error"].get<std::string>().find("/nonexistent/libk4a.so.1.4"),
            std::string::npos);
  EXPECT_TRUE(n.contains("usb"));
}

// Poses of a fast replay, by device time.
std::map<std::int64_t, core::Se3> replayPoses(const std::string& dir, const std::string& csv,
                                              const std::string& extra) {
  std::map<std::int64_t, core::Se3> out;
  const std::string log = csv + ".txt";
  EXPECT_EQ(run(g_nasion + " run --replay " + dir + " --fast --quiet --domain 67 --dds-config " +
                kDds + " --poses-out " + csv + extra + " > " + log + " 2>&1"),
            0)
      << readText(log);
  auto rows = core::loadPoseCsv(csv);
  EXPECT_TRUE(rows.ok()) << (rows.ok() ? "" : rows.error().message);
  if (!rows.ok()) return out;
  for (const core::PoseRow& r : *rows)
    if (r.valid) out[r.tUs] = r.ref_T_head;
  return out;
}

TEST(HilLive, ARecordingMadeThroughTheDoubleReplaysToTheSamePoses) {
  const Live& l = live();
  const std::string rec = l.dir + "/recorded";
  std::filesystem::remove_all(rec);
  const std::string out = l.dir + "/record.txt";
  ASSERT_EQ(
      run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir + " " + g_nasion +
          " record --config " + l.config + " --out " + rec + " --duration-s 2 > " + out + " 2>&1"),
      0)
      << readText(out);
  // The recorded devices are the devices: serial, firmware, calibration, modes, roles.
  for (int d = 0; d < 2; ++d) {
    const char* name = d == 0 ? "/master.mkv" : "/subordinate.mkv";
    auto a = hal::RecordedSource::open(l.dir + name);
    auto b = hal::RecordedSource::open(rec + name);
    ASSERT_TRUE(a.ok() && b.ok()) << readText(out);
    EXPECT_EQ((*b)->info().device.serial, (*a)->info().device.serial);
    EXPECT_EQ((*b)->info().device.colorFirmware, (*a)->info().device.colorFirmware);
    EXPECT_EQ((*b)->info().calibrationJson, (*a)->info().calibrationJson);
    EXPECT_EQ((*b)->info().config.syncMode, (*a)->info().config.syncMode);
    EXPECT_EQ((*b)->info().config.colorResolution, (*a)->info().config.colorResolution);
    EXPECT_EQ((*b)->info().config.subordinateDelayOffMasterUs,
              (*a)->info().config.subordinateDelayOffMasterUs);
    hal::PooledCapture c;
    int n = 0;
    while ((*b)->next(c) == hal::ReadStatus::Ok) {
      ++n;
      c.frame.reset();
    }
    EXPECT_GE(n, 55) << name << ": 2 s at 30 fps";
    EXPECT_LE(n, 62) << name;
  }
  EXPECT_TRUE(std::filesystem::exists(rec + "/rig.json"));
  EXPECT_TRUE(std::filesystem::exists(rec + "/subject.phm"));
  // The same captures replay to the same poses as the session they came from.
  const auto mine = replayPoses(rec, l.dir + "/recorded-poses.csv", "");
  const auto theirs = replayPoses(l.dir, l.dir + "/original-poses.csv", " --duration-s 2.1");
  std::size_t matched = 0;
  double worstMm = 0, worstDeg = 0;
  for (const auto& [t, T] : mine) {
    const auto it = theirs.find(t);
    if (it == theirs.end()) continue;
    ++matched;
    worstMm = std::max(worstMm, (T.translation() - it->second.translation()).norm());
    worstDeg = std::max(worstDeg, T.rotation().angularDistance(it->second.rotation()) * 180 / M_PI);
  }
  std::printf(
      "[ figure ] nasion record through libk4a_double, 2 s: %zu valid poses replayed, %zu at the "
      "original's device times; largest difference %.2e mm, %.2e deg\n",
      mine.size(), matched, worstMm, worstDeg);
  EXPECT_GE(matched, 50u);
  EXPECT_GE(matched, mine.size() * 9 / 10);
  EXPECT_LT(worstMm, 0.05);
  EXPECT_LT(worstDeg, 0.01);
}

// Each capture and the TMS trigger track's edges of a recording (device times, us).
struct Contents {
  std::vector<std::int64_t> captures;
  std::vector<std::pair<std::uint32_t, std::int64_t>> pulses;  // index, rising edge's time
};

Contents contentsOf(const std::string& path) {
  Contents c;
  auto s = hal::RecordedSource::open(path);
  EXPECT_TRUE(s.ok()) << path;
  if (!s.ok()) return c;
  hal::PooledCapture pc;
  hal::DataEvent ev[8];
  const auto drain = [&] {
    for (std::size_t n; (n = (*s)->drainEvents(ev)) > 0;) {
      for (std::size_t i = 0; i < n; ++i) {
        hal::TriggerRecord r;
        if (hal::decodeTrigger({ev[i].payload, ev[i].size}, r) && r.edge == 1)
          c.pulses.emplace_back(r.index, ev[i].deviceTimestampUs);
      }
    }
  };
  while ((*s)->next(pc) == hal::ReadStatus::Ok) {
    c.captures.push_back(pc.capture.deviceTimestampUs);
    pc.frame.reset();
    drain();
  }
  drain();
  return c;
}

double latencyP50Of(const std::string& runOutput) {
  const std::size_t at = runOutput.find("latency p50 ");
  return at == std::string::npos ? -1 : std::stod(runOutput.substr(at + 12));
}

// The run summary's line about the recording alongside: "recorded to DIR: M/S captures (DM/DS
// the recorder was behind for), ...".
struct RecordSummary {
  bool found = false;
  unsigned long long counted[2] = {0, 0}, behind[2] = {0, 0};
};

RecordSummary recordSummary(const std::string& report, const std::string& rec) {
  RecordSummary r;
  const std::string tag = "nasion run: recorded to " + rec + ": ";
  const std::size_t at = report.find(tag);
  r.found = at != std::string::npos &&
            std::sscanf(report.c_str() + at + tag.size(), "%llu/%llu captures (%llu/%llu",
                        &r.counted[0], &r.counted[1], &r.behind[0], &r.behind[1]) == 4;
  return r;
}

// `nasion run --record` of a live run through the double: both devices recorded alongside the
// tracking, which replays to the poses of the session the double played.
TEST(HilLive, ALiveRunRecordedAlongsideReplaysToTheSamePoses) {
  const Live& l = live();
  const std::string rec = l.dir + "/run-recorded";
  std::filesystem::remove_all(rec);
  const std::string out = l.dir + "/run-record.txt";
  const std::string livePoses = l.dir + "/run-record-live-poses.csv";
  ASSERT_EQ(run("NASION_K4A_LIBRARY=" + g_double + " K4A_DOUBLE_DEVICES=" + l.dir + " " + g_nasion +
                " run --config " + l.config + " --quiet --domain 70 --dds-config " + kDds +
                " --record " + rec + " --poses-out " + livePoses + " > " + out + " 2>&1"),
            0)
      << readText(out);
  const std::string report = readText(out);
  const RecordSummary sum = recordSummary(report, rec);
  ASSERT_TRUE(sum.found) << report;
  const unsigned long long(&counted)[2] = sum.counted;
  const unsigned long long(&behind)[2] = sum.behind;
  const Contents m = contentsOf(rec + "/master.mkv");
  const Contents s = contentsOf(rec + "/subordinate.mkv");
  EXPECT_TRUE(std::filesystem::exists(rec + "/rig.json"));
  EXPECT_TRUE(std::filesystem::exists(rec + "/subject.phm"));
  EXPECT_EQ(m.captures.size(), counted[0]) << "the summary counts what is in the file";
  EXPECT_EQ(s.captures.size(), counted[1]);
  EXPECT_TRUE(m.pulses.empty()) << "a live run here has no trigger edges";
  // Every capture the tracker saw is in the recording (the copy is made before the hand-over),
  // unless the recorder was behind for it (counted).
  auto live = core::loadPoseCsv(livePoses);
  ASSERT_TRUE(live.ok());
  std::size_t tracked = 0, inRecording = 0;
  for (const core::PoseRow& r : *live) {
    ++tracked;
    inRecording += std::binary_search(m.captures.begin(), m.captures.end(), r.tUs);
  }
  EXPECT_GE(tracked, 30u) << report;
  EXPECT_GE(inRecording + behind[0], tracked) << report;
  // The recording replays to the poses of the session the double played, where it holds every
  // capture the double delivered (a loaded machine makes the live run miss some: the double
  // drops what is not read in time, as a device does, and then the replays differ).
  const auto mine = replayPoses(rec, l.dir + "/run-recorded-poses.csv", "");
  const auto theirs = replayPoses(l.dir, l.dir + "/run-original-poses.csv", " --duration-s 3.1");
  std::size_t matched = 0;
  double worstMm = 0, worstDeg = 0;
  // The run's end stops the two capture threads apart: the recording's last master capture may
  // have lost its partner (a degraded pose there), so the last is not compared.
  const std::int64_t last = mine.empty() ? 0 : mine.rbegin()->first;
  for (const auto& [t, T] : mine) {
    const auto it = theirs.find(t);
    if (it == theirs.end() || t == last) continue;
    ++matched;
    worstMm = std::max(worstMm, (T.translation() - it->second.translation()).norm());
    worstDeg = std::max(worstDeg, T.rotation().angularDistance(it->second.rotation()) * 180 / M_PI);
  }
  const bool complete = m.captures.size() >= 90 && s.captures.size() >= 89;
  std::printf(
      "[ figure ] nasion run --record, live through libk4a_double (720p, 3 s): %zu/%zu captures "
      "recorded (%llu/%llu the recorder was behind for), %zu of the %zu tracked; tracker latency "
      "p50 %.1f ms while recording; %zu valid poses replayed, %zu at the original's device times, "
      "largest difference %.2e mm, %.2e deg%s\n",
      m.captures.size(), s.captures.size(), behind[0], behind[1], inRecording, tracked,
      latencyP50Of(report), mine.size(), matched, worstMm, worstDeg,
      complete ? "" : " (the live run missed captures: not compared)");
  if (complete) {
    EXPECT_GE(matched, 80u);
    EXPECT_LT(worstMm, 0.05);
    EXPECT_LT(worstDeg, 0.01);
  }
}

// `nasion run --replay --record`: the TMS pulses the box saw go into the new recording's trigger
// track at the device times the box gave them (its pulse log's), so that it replays with them.
TEST(HilLive, TheRecordingAlongsideCarriesThePulsesTheBoxSaw) {
  const Live& l = live();
  const std::string rec = l.dir + "/replay-recorded";
  std::filesystem::remove_all(rec);
  const std::string out = l.dir + "/replay-record.txt";
  const std::string pulseLog = l.dir + "/replay-record-pulses.csv";
  std::remove(pulseLog.c_str());
  ASSERT_EQ(run(g_nasion + " run --replay " + l.dir + " --quiet --domain 71 --dds-config " + kDds +
                " --record " + rec + " --pulse-log " + pulseLog + " > " + out + " 2>&1"),
            0)
      << readText(out);
  // POSE,seq,kernel_ns,wall_ns,device_us,...
  std::vector<std::int64_t> logged;
  std::istringstream lines(readText(pulseLog));
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("POSE,", 0) != 0) continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    if (f.size() > 4) logged.push_back(std::stoll(f[4]));
  }
  const Contents original = contentsOf(l.dir + "/master.mkv");
  const Contents recorded = contentsOf(rec + "/master.mkv");
  ASSERT_EQ(original.pulses.size(), 4u);
  ASSERT_EQ(logged.size(), original.pulses.size()) << readText(out);
  ASSERT_EQ(recorded.pulses.size(), original.pulses.size()) << readText(out);
  double worstUs = 0;
  for (std::size_t i = 0; i < original.pulses.size(); ++i) {
    EXPECT_EQ(recorded.pulses[i].first, i);
    EXPECT_EQ(recorded.pulses[i].second, logged[i]) << "pulse " << i;
    worstUs = std::max(worstUs, static_cast<double>(std::llabs(recorded.pulses[i].second -
                                                               original.pulses[i].second)));
  }
  // The captures: each at an original device time, in order; those missing are the ones the
  // summary says the recorder was behind for (a loaded machine: it yields to the tracker).
  const std::string report = readText(out);
  const RecordSummary sum = recordSummary(report, rec);
  ASSERT_TRUE(sum.found) << report;
  const unsigned long long(&counted)[2] = sum.counted;
  const unsigned long long(&behind)[2] = sum.behind;
  std::size_t same = 0;
  for (const std::int64_t t : recorded.captures)
    same += std::binary_search(original.captures.begin(), original.captures.end(), t);
  EXPECT_TRUE(std::is_sorted(recorded.captures.begin(), recorded.captures.end()));
  std::printf(
      "[ figure ] nasion run --replay --record: %zu of %zu captures recorded (%llu the recorder "
      "was behind for), each at an original device time: %zu; %zu pulses at the pulse log's "
      "device times, %.0f us at most from the original edges (the box's host-to-device clock "
      "mapping)\n",
      recorded.captures.size(), original.captures.size(), behind[0], same, recorded.pulses.size(),
      worstUs);
  EXPECT_EQ(same, recorded.captures.size()) << report;
  EXPECT_EQ(recorded.captures.size(), counted[0]) << report;
  EXPECT_GE(recorded.captures.size() + behind[0] + 1, original.captures.size()) << report;
  EXPECT_GE(recorded.captures.size(), 10u) << report;  // 21 of 105 with two compilers beside it
  EXPECT_LT(worstUs, 100'000.0) << "a pulse recorded at another moment of the session";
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
