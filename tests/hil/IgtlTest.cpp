// hil: `nasion run --replay --igtl-port` as a process and OpenIGTLink's own example client,
// ReceiveClient (built from Debian's openigtlink-examples sources), connected to it: every
// TRANSFORM it prints is the published pose (the appliance's Pose CSV), in order, and every
// invalid pose arrives as a STATUS (code 13, NOT_READY) in its place.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"

namespace nasion {
namespace {

std::string g_nasion, g_receiveClient;

struct Event {
  std::string type;  // TRANSFORM, STATUS, POINT, POLYDATA
  int code = 0;      // STATUS
  core::Mat3 R = core::Mat3::Identity();
  core::Vec3 t = core::Vec3::Zero();
};

// ReceiveClient prints each message's header and STATUS fields on stderr, each TRANSFORM's matrix
// (igtl::PrintMatrix: 4 rows between "=============" lines) on stdout.
std::vector<Event> parseReceiveClient(const std::string& errPath, const std::string& outPath) {
  std::vector<Event> events;
  std::ifstream err(errPath);
  for (std::string line; std::getline(err, line);) {
    if (line.rfind("Receiving TRANSFORM", 0) == 0) events.push_back({"TRANSFORM"});
    if (line.rfind("Receiving STATUS", 0) == 0) events.push_back({"STATUS"});
    if (line.rfind("Receiving POINT", 0) == 0) events.push_back({"POINT"});
    if (line.rfind("Receiving : POLYDATA", 0) == 0) events.push_back({"POLYDATA"});
    if (line.rfind(" Code      : ", 0) == 0 && !events.empty())
      events.back().code = std::stoi(line.substr(13));
  }
  std::ifstream out(outPath);
  std::size_t next = 0;
  for (std::string line; std::getline(out, line);) {
    if (line != "=============") continue;
    double m[3][4];
    for (auto& row : m) {
      std::getline(out, line);
      std::replace(line.begin(), line.end(), ',', ' ');
      std::istringstream s(line);
      s >> row[0] >> row[1] >> row[2] >> row[3];
    }
    std::getline(out, line);  // 0, 0, 0, 1
    std::getline(out, line);  // =============
    while (next < events.size() && events[next].type != "TRANSFORM") ++next;
    if (next == events.size()) break;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) events[next].R(r, c) = m[r][c];
      events[next].t[r] = m[r][3];
    }
    ++next;
  }
  return events;
}

// The appliance's Pose CSV as what it should send: a TRANSFORM per valid pose, a STATUS 13 per
// invalid one (STATUS 1 on a change to a valid state is left out on both sides).
std::vector<Event> expected(const std::string& csvPath) {
  std::vector<Event> events;
  std::ifstream in(csvPath);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::istringstream s(line);
    for (std::string c; std::getline(s, c, ',');) f.push_back(c);
    if (f.size() < 11) continue;
    if (f[2] != "1") {
      events.push_back({"STATUS", 13});
      continue;
    }
    const core::Quat q(std::stod(f[7]), std::stod(f[8]), std::stod(f[9]), std::stod(f[10]));
    events.push_back({"TRANSFORM", 0, q.normalized().toRotationMatrix(),
                      core::Vec3(std::stod(f[4]), std::stod(f[5]), std::stod(f[6]))});
  }
  return events;
}

bool same(const Event& a, const Event& b) {
  if (a.type != b.type || a.code != b.code) return false;
  if (a.type != "TRANSFORM") return true;
  return (a.t - b.t).cwiseAbs().maxCoeff() < 0.01 && (a.R - b.R).cwiseAbs().maxCoeff() < 1e-4;
}

int run(const std::string& cmd) {
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

TEST(HilIgtl, ReceiveClientGetsEveryPublishedPoseInOrderAndAStatusForEachInvalidOne) {
  auto det = landmarks::Detector::create();
  ASSERT_TRUE(det.ok());
  auto subject = sim::makeSubject(sim::defaultAssets(), 4, **det);
  ASSERT_TRUE(subject.ok());
  sim::SessionOptions o;
  o.outDir = ::testing::TempDir() + "/nasion-hil-igtl";
  o.color = core::ColorResolution::R720p;
  o.preset = sim::Preset::Random;
  o.durationS = 4.0;
  o.occlusions.push_back({1.5, 1.0, sim::Occlusion::Kind::Operator});  // invalid poses
  ASSERT_TRUE(sim::writeSession(o, *subject).ok());
  ASSERT_TRUE(phm::savePhm(subject->model, o.outDir + "/subject.phm").ok());

  const std::string tmp = ::testing::TempDir() + "/nasion-hil-igtl-";
  const int port = 20000 + static_cast<int>(::getpid() % 20000);
  // ReceiveClient exits when the server closes the connection (the appliance's end); it says
  // "Cannot connect" and exits while the appliance is still booting, so it is retried.
  const std::string client = "for i in $(seq 400); do " + g_receiveClient + " 127.0.0.1 " +
                             std::to_string(port) + " > " + tmp + "out.txt 2> " + tmp +
                             "err.txt; grep -q 'Cannot connect' " + tmp +
                             "err.txt || break; sleep 0.02; done";
  const std::string appliance = g_nasion + " run --replay " + o.outDir +
                                " --quiet --domain 69 --igtl-port " + std::to_string(port) +
                                " --poses-out " + tmp + "poses.csv > " + tmp + "run.txt 2>&1";
  ASSERT_EQ(run("(" + client + ") & " + appliance + "; rc=$?; wait; exit $rc"), 0)
      << "see " << tmp << "run.txt";

  const std::vector<Event> got = parseReceiveClient(tmp + "err.txt", tmp + "out.txt");
  ASSERT_GE(got.size(), 2u);
  EXPECT_EQ(got[0].type, "POINT");  // the model first
  EXPECT_EQ(got[1].type, "POLYDATA");
  std::vector<Event> poses;  // what each pose sent, without STATUS 1 (state changes)
  std::size_t stateChanges = 0;
  for (std::size_t i = 2; i < got.size(); ++i) {
    if (got[i].type == "STATUS" && got[i].code != 13) {
      stateChanges += got[i].code == 1 ? 1 : 0;
      continue;
    }
    poses.push_back(got[i]);
  }
  const std::vector<Event> want = expected(tmp + "poses.csv");
  ASSERT_FALSE(poses.empty());
  // Where the client came in: the published pose its first TRANSFORM is.
  std::size_t firstT = 0;
  while (firstT < poses.size() && poses[firstT].type != "TRANSFORM") ++firstT;
  ASSERT_LT(firstT, poses.size());
  std::size_t at = 0;
  while (at < want.size() && !same(poses[firstT], want[at])) ++at;
  ASSERT_LT(at, want.size()) << "the first TRANSFORM is no published pose";
  ASSERT_GE(at, firstT);
  const std::size_t offset = at - firstT;
  ASSERT_LE(offset + poses.size(), want.size());
  std::size_t mismatches = 0, invalid = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    mismatches += same(poses[k], want[offset + k]) ? 0 : 1;
    invalid += poses[k].type == "STATUS" ? 1 : 0;
  }
  std::printf(
      "[ figure ] ReceiveClient: %zu of %zu published poses (from #%zu), %zu STATUS for invalid "
      "ones, %zu state changes, %zu mismatches\n",
      poses.size(), want.size(), offset, invalid, stateChanges, mismatches);
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(offset + poses.size(), want.size()) << "every pose up to the end arrived";
  EXPECT_GE(poses.size(), want.size() * 2 / 3) << "the client connected while booting";
  EXPECT_GT(invalid, 0u) << "the occlusion's invalid poses arrived as STATUS";
  EXPECT_GT(stateChanges, 0u);
}

}  // namespace
}  // namespace nasion

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 3) {
    std::fprintf(stderr, "usage: test_igtl NASION RECEIVE_CLIENT\n");
    return 2;
  }
  nasion::g_nasion = argv[1];
  nasion::g_receiveClient = argv[2];
  return RUN_ALL_TESTS();
}
