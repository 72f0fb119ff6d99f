// hil: `nasion run --config LIVE.yaml` on a live rig, the two Azure Kinects being
// tests/k4a_double's libk4a_double.so over a synthetic session (NASION_K4A_LIBRARY): the appliance
// opens both by serial, starts the subordinate before the master, tracks at the devices' pace,
// and its poses match the session's truth. Without libk4a the same configuration exits 2.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "nasion/hal/camera/recorded/RecordedSource.hpp"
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
