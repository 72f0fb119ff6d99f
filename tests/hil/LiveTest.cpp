// hil: `nasion run --config LIVE.yaml` on a live rig, the two Azure Kinects being
// tests/k4a_double's libk4a_double.so over a synthetic session (NASION_K4A_LIBRARY): the appliance
// opens both by serial, starts the subordinate before the master, tracks at the devices' pace,
// and its poses match the session's truth. Without libk4a the same configuration exits 2.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <string>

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
