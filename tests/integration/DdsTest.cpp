// Processes over real Cyclone DDS on loopback: the test publisher (comms::Publisher) and
// `nasion echo` exchange every topic with its documented QoS.
// argv: NASION TEST_PUBLISHER CYCLONE_XML
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

std::string g_nasion, g_publisher, g_config;

struct Proc {
  pid_t pid = -1;
  int out = -1;
  std::string buffer;
};

Proc spawn(const std::vector<std::string>& args) {
  int pipefd[2];
  if (pipe(pipefd) != 0) return {};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 1);
  posix_spawn_file_actions_addclose(&fa, pipefd[0]);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  Proc p;
  if (posix_spawn(&p.pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) p.pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  close(pipefd[1]);
  p.out = pipefd[0];
  fcntl(p.out, F_SETFL, O_NONBLOCK);
  return p;
}

// Reads whatever the process printed, waiting up to timeoutMs for more.
void pump(Proc& p, int timeoutMs) {
  pollfd pfd{p.out, POLLIN, 0};
  if (poll(&pfd, 1, timeoutMs) <= 0) return;
  char buf[65536];
  ssize_t n;
  while ((n = read(p.out, buf, sizeof buf)) > 0) p.buffer.append(buf, static_cast<std::size_t>(n));
}

int waitExit(Proc& p, double timeoutS) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeoutS);
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    pump(p, 20);
    if (waitpid(p.pid, &status, WNOHANG) == p.pid) {
      pump(p, 0);
      close(p.out);
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
  }
  kill(p.pid, SIGKILL);
  waitpid(p.pid, &status, 0);
  close(p.out);
  return -1;
}

std::vector<nlohmann::json> lines(const std::string& out) {
  std::vector<nlohmann::json> v;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded()) v.push_back(j);
  }
  return v;
}

std::vector<std::string> echo(const std::string& domain, std::vector<std::string> extra) {
  std::vector<std::string> a = {g_nasion, "echo",     "--json", "--domain",
                                domain,   "--config", g_config};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

std::int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

TEST(Dds, EveryTopicReachesEcho) {
  // 8 of the 10 poses are valid and mirror to ROS as 8 poses + 8 TF; 10 native poses, 5 triggers
  // (each with a valid pose, so 5 ROS pulse poses), 1 status, 1 model: 38 samples.
  Proc e = spawn(echo("61", {"all", "--count", "38", "--timeout-s", "20"}));
  Proc p = spawn({g_publisher, "topics", g_config, "61"});
  const int echoRc = waitExit(e, 25);
  EXPECT_EQ(waitExit(p, 10), 0);
  ASSERT_EQ(echoRc, 0) << e.buffer;
  std::map<std::string, std::vector<nlohmann::json>> by;
  for (auto& j : lines(e.buffer)) by[j["topic"]].push_back(j);
  ASSERT_EQ(by["head_pose"].size(), 10u);
  ASSERT_EQ(by["trigger_event"].size(), 5u);
  ASSERT_EQ(by["device_status"].size(), 1u);
  ASSERT_EQ(by["head_model"].size(), 1u);
  ASSERT_EQ(by["ros_head_pose"].size(), 8u);  // invalid poses are not mirrored to ROS
  ASSERT_EQ(by["ros_tf"].size(), 8u);
  ASSERT_EQ(by["ros_pulse_pose"].size(), 5u);  // rt/nasion/pulse_pose, geometry_msgs/PoseStamped
  const auto& pp = by["ros_pulse_pose"][4];
  EXPECT_EQ(pp["frame_id"], "nasion_ref");
  EXPECT_NEAR(pp["position_m"][2].get<double>(), 0.7, 1e-9);
  EXPECT_GT(pp["stamp"]["sec"].get<std::int64_t>(), 1'600'000'000) << "the pulse on the wall clock";
  const auto& p0 = by["head_pose"][0];
  EXPECT_EQ(p0["seq"], 1);
  EXPECT_EQ(p0["status"], "TRACKING");
  EXPECT_EQ(p0["method"], "FUSED");
  EXPECT_DOUBLE_EQ(p0["t_mm"][2].get<double>(), 700.0);
  EXPECT_DOUBLE_EQ(p0["covariance"][0].get<double>(), 0.25);
  EXPECT_EQ(by["head_pose"][4]["valid"], false);
  EXPECT_GT(p0["publish_monotonic_ns"].get<std::int64_t>(), 0);
  EXPECT_LT(p0["receive_monotonic_ns"].get<std::int64_t>() -
                p0["publish_monotonic_ns"].get<std::int64_t>(),
            1'000'000'000);
  const auto& r0 = by["ros_head_pose"][0];
  EXPECT_EQ(r0["frame_id"], "nasion_ref");
  EXPECT_NEAR(r0["position_m"][2].get<double>(), 0.7, 1e-12);  // metres
  // x variance in ROS order: 0.25 mm^2 plus the rotation variance seen at the head's position
  // (t_z^2 + t_y^2) * 1e-5 rad^2, in m^2 (comms::rosCovariance).
  EXPECT_NEAR(r0["covariance"][0].get<double>(), (0.25 + (700.0 * 700.0 + 25.0) * 1e-5) * 1e-6,
              1e-15);
  EXPECT_NEAR(r0["covariance"][35].get<double>(), 1e-5, 1e-15);  // radians unchanged
  EXPECT_EQ(by["ros_tf"][0]["child_frame_id"], "nasion_head");
  EXPECT_EQ(by["trigger_event"][4]["seq"], 5);
  EXPECT_EQ(by["device_status"][0]["cameras"][1]["drops"], 2);
  EXPECT_EQ(by["device_status"][0]["state"], "TRACKING");
  EXPECT_EQ(by["head_model"][0]["subject_id"], "synthetic-07");
  EXPECT_EQ(by["head_model"][0]["points"][1]["name"], "Cz");
}

TEST(Dds, ABurstOfTriggersAt1kHzLosesNone) {
  Proc e = spawn(echo("62", {"trigger_event", "--count", "1000", "--timeout-s", "30"}));
  Proc p = spawn({g_publisher, "burst", g_config, "62"});
  const int echoRc = waitExit(e, 35);
  EXPECT_EQ(waitExit(p, 10), 0);
  ASSERT_EQ(echoRc, 0) << e.buffer.substr(0, 500);
  std::set<std::uint64_t> seqs;
  for (auto& j : lines(e.buffer)) seqs.insert(j["seq"].get<std::uint64_t>());
  EXPECT_EQ(seqs.size(), 1000u);
  EXPECT_EQ(*seqs.begin(), 1u);
  EXPECT_EQ(*seqs.rbegin(), 1000u);
}

TEST(Dds, ALateJoinerGetsHeadModelAndDeviceStatus) {
  Proc p = spawn({g_publisher, "late", g_config, "63", "--seconds", "8"});
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // published long before we join
  Proc e = spawn(echo("63", {"head_model", "device_status", "--count", "2", "--timeout-s", "5"}));
  const int echoRc = waitExit(e, 8);
  kill(p.pid, SIGTERM);
  waitExit(p, 5);
  ASSERT_EQ(echoRc, 0) << e.buffer;
  std::set<std::string> topics;
  for (auto& j : lines(e.buffer)) topics.insert(j["topic"]);
  EXPECT_EQ(topics, (std::set<std::string>{"head_model", "device_status"}));
}

TEST(Dds, LivelinessRevealsAKilledPublisherWithinOneSecond) {
  Proc p = spawn({g_publisher, "live", g_config, "64"});
  Proc e = spawn(echo("64", {"head_pose", "--watch-liveliness", "--timeout-s", "20"}));
  // Wait until poses flow.
  for (int i = 0; i < 200 && e.buffer.find("head_pose") == std::string::npos; ++i) pump(e, 50);
  ASSERT_NE(e.buffer.find("\"topic\":\"head_pose\""), std::string::npos) << "no poses arrived";
  const std::int64_t killedAt = monotonicNs();
  kill(p.pid, SIGKILL);
  int status = 0;
  waitpid(p.pid, &status, 0);
  std::int64_t lostAt = 0;
  for (int i = 0; i < 60 && lostAt == 0; ++i) {
    pump(e, 50);
    for (auto& j : lines(e.buffer)) {
      if (j.contains("event") && j["event"] == "writer_lost")
        lostAt = j["monotonic_ns"].get<std::int64_t>();
    }
  }
  kill(e.pid, SIGTERM);
  waitExit(e, 5);
  ASSERT_NE(lostAt, 0) << "the echo never noticed the killed publisher";
  const double delayS = static_cast<double>(lostAt - killedAt) / 1e9;
  std::printf("liveliness: killed publisher noticed after %.3f s\n", delayS);
  EXPECT_LT(delayS, 1.0);
}

TEST(Dds, EchoTimesOutWithoutAPublisher) {
  Proc e = spawn(echo("65", {"head_pose", "--count", "1", "--timeout-s", "0.5"}));
  EXPECT_EQ(waitExit(e, 5), 1);
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s NASION TEST_PUBLISHER CYCLONE_XML\n", argv[0]);
    return 2;
  }
  g_nasion = argv[1];
  g_publisher = argv[2];
  g_config = argv[3];
  return RUN_ALL_TESTS();
}
