// DDS Security over loopback with Debian's Cyclone plugins and certificates made at test time by
// toolchain/make-dds-security.sh (nothing secret is committed). Every participant runs in its
// own process (fork before any DDS call: one Cyclone domain per process, each with its own
// identity); each child writes what it saw to a result file. The box publishes HeadPose with
// t = (1, 2, 3) mm; intruders publish t = (666, ...) mm.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "nasion/comms/Bus.hpp"

namespace nasion::comms {
namespace {

using Clock = std::chrono::steady_clock;
using Results = std::map<std::string, long>;

std::string g_dir;  // the security material of this run
std::uint32_t g_domain = 0;

DdsConfig config(const std::string& dir, const std::string& identity) {
  DdsConfig c;
  c.domainId = g_domain;
  c.cycloneConfig = "file://" NASION_SOURCE_DIR "/board/loopback/cyclonedds.xml";
  c.rosMirror = false;
  c.security.enabled = !dir.empty();
  c.security.dir = dir;
  c.security.identity = identity;
  return c;
}

// Runs body in a child process; the child writes its results to dir/name.result.
pid_t spawn(const std::string& name, const std::function<Results()>& body) {
  const pid_t pid = fork();
  if (pid != 0) return pid;
  Results r = body();
  std::ofstream f(g_dir + "/" + name + ".result");
  for (const auto& [k, v] : r) f << k << ' ' << v << '\n';
  f.close();
  std::fflush(stdout);
  _exit(0);
}

Results collect(const std::string& name, pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << name << " died";
  Results r;
  std::ifstream f(g_dir + "/" + name + ".result");
  std::string k;
  long v = 0;
  while (f >> k >> v) r[k] = v;
  EXPECT_FALSE(r.empty()) << name << " wrote no results";
  return r;
}

// Publishes HeadPose (t.x = x) at 100 Hz for `ms`; with readCommands, counts the commands.
Results publisher(const DdsConfig& base, double x, int ms, bool readCommands) {
  DdsConfig c = base;
  c.readCommands = readCommands;
  auto p = Publisher::create(c);
  if (!p.ok()) {
    std::fprintf(stderr, "publisher: %s\n", p.error().message.c_str());
    return {{"created", 0}};
  }
  Results r{{"created", 1}, {"commands", 0}, {"published", 0}};
  HeadPoseMsg m;
  m.valid = true;
  m.status = TrackingStatus::Tracking;
  m.ref_T_head = core::Se3(core::Quat::Identity(), core::Vec3(x, 2, 3));
  CommandMsg got[8];
  const auto end = Clock::now() + std::chrono::milliseconds(ms);
  while (Clock::now() < end) {
    if ((*p)->publish(m).ok()) ++r["published"];
    r["commands"] += static_cast<long>((*p)->takeCommands(got));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return r;
}

// Receives HeadPose for `ms`: how many from the box (x = 1) and from anyone else.
Results receiver(const DdsConfig& c, int ms) {
  auto s = Subscriber::create(c, std::vector<Topic>{Topic::HeadPose});
  if (!s.ok()) {
    std::fprintf(stderr, "receiver: %s\n", s.error().message.c_str());
    return {{"created", 0}};
  }
  Results r{{"created", 1}, {"box", 0}, {"other", 0}};
  std::vector<Sample> batch(32);
  const auto end = Clock::now() + std::chrono::milliseconds(ms);
  while (Clock::now() < end) {
    auto n = (*s)->take(batch, 50'000'000);
    if (!n.ok()) break;
    for (std::size_t i = 0; i < *n; ++i)
      ++r[batch[i].pose.ref_T_head.translation().x() == 1.0 ? "box" : "other"];
  }
  return r;
}

// Tries to send `count` CONFIRMs: how many matched readers it ever saw, how many it wrote.
Results commander(const DdsConfig& c, int count, int ms) {
  auto w = CommandWriter::create(c);
  if (!w.ok()) {
    std::fprintf(stderr, "commander: %s\n", w.error().message.c_str());
    return {{"created", 0}};
  }
  Results r{{"created", 1}, {"matched", 0}, {"sent", 0}};
  const auto end = Clock::now() + std::chrono::milliseconds(ms);
  while (Clock::now() < end && (*w)->matchedReaders() == 0)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  r["matched"] = (*w)->matchedReaders();
  CommandMsg m;
  for (int i = 0; i < count; ++i) {
    m.seq = static_cast<std::uint64_t>(i + 1);
    if ((*w)->send(m).ok()) ++r["sent"];
  }
  if (r["matched"] > 0) (void)(*w)->waitForAcks(1'000'000'000);
  std::this_thread::sleep_until(end);
  return r;
}

class SecureDds : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const char* tmp = std::getenv("TEST_TMPDIR");
    std::string base = tmp != nullptr ? tmp : "/tmp";
    std::string templ = base + "/nasion-dds-security-XXXXXX";
    ASSERT_NE(mkdtemp(templ.data()), nullptr);
    g_dir = templ;
    g_domain = 200 + static_cast<std::uint32_t>(::getpid() % 30);
    const std::string cmd = NASION_SOURCE_DIR "/toolchain/make-dds-security.sh --test " + g_dir +
                            " > " + g_dir + "/make.log 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0)
        << "make-dds-security.sh failed: see " << g_dir << "/make.log";
  }
  void SetUp() override {
    DdsSecurity s;
    s.enabled = true;
    s.dir = g_dir;
    s.identity = "box";
    const std::string why = checkSecurity(s);
    if (why.find("plugin") != std::string::npos) GTEST_SKIP() << why;
    ASSERT_EQ(why, "");
  }
};

TEST_F(SecureDds, AnAuthenticatedConsumerReceivesAndAnIntruderNeitherReceivesNorPublishes) {
  const std::string rogue = g_dir + "/rogue";
  const pid_t box = spawn("box", [] { return publisher(config(g_dir, "box"), 1, 4000, false); });
  const pid_t consumer =
      spawn("consumer", [] { return receiver(config(g_dir, "consumer"), 4000); });
  // A complete identity of its own that the box's CA never signed, and a plain participant.
  const pid_t intruderOut =
      spawn("intruder_pub", [&] { return publisher(config(rogue, "intruder"), 666, 4000, false); });
  const pid_t intruderIn =
      spawn("intruder_sub", [&] { return receiver(config(rogue, "intruder"), 4000); });
  const pid_t plainOut =
      spawn("plain_pub", [] { return publisher(config("", ""), 666, 4000, false); });
  const pid_t plainIn = spawn("plain_sub", [] { return receiver(config("", ""), 4000); });
  Results b = collect("box", box), c = collect("consumer", consumer);
  Results ip = collect("intruder_pub", intruderOut), is = collect("intruder_sub", intruderIn);
  Results pp = collect("plain_pub", plainOut), ps = collect("plain_sub", plainIn);
  ASSERT_EQ(b["created"], 1);
  ASSERT_EQ(c["created"], 1);
  EXPECT_GE(c["box"], b["published"] / 4) << "the authenticated consumer got too few poses";
  EXPECT_GT(c["box"], 50);
  // The intruders did run (their own participants work), yet nothing crossed.
  EXPECT_EQ(ip["created"], 1);
  EXPECT_GT(ip["published"], 100);
  EXPECT_GT(pp["published"], 100);
  EXPECT_EQ(c["other"], 0) << "the consumer accepted a HeadPose that is not the box's";
  EXPECT_EQ(is["created"], 1);
  EXPECT_EQ(is["box"], 0) << "a participant the CA never signed read the box's poses";
  EXPECT_EQ(ps["box"], 0) << "an unauthenticated participant read the box's poses";
  std::printf(
      "box published %ld, consumer received %ld; intruders published %ld + %ld, "
      "received %ld + %ld of the box's\n",
      b["published"], c["box"], ip["published"], pp["published"], is["box"], ps["box"]);
}

TEST_F(SecureDds, APermittedConsumerCannotPublishTheBoxsTopics) {
  // Publisher::create makes a writer on every box topic: the consumer's permissions refuse it.
  const pid_t asConsumer =
      spawn("consumer_pub", [] { return publisher(config(g_dir, "consumer"), 666, 100, false); });
  const pid_t asBox =
      spawn("box_pub", [] { return publisher(config(g_dir, "box"), 1, 100, false); });
  EXPECT_EQ(collect("consumer_pub", asConsumer)["created"], 0)
      << "the consumer could create writers on the box's topics";
  EXPECT_EQ(collect("box_pub", asBox)["created"], 1) << "the positive control: the box can";
  // Only the permitted may write nasion/command: the observer (read-only) may not.
  const pid_t observer =
      spawn("observer_cmd", [] { return commander(config(g_dir, "observer"), 1, 100); });
  EXPECT_EQ(collect("observer_cmd", observer)["created"], 0)
      << "a read-only identity could create a nasion/command writer";
}

TEST_F(SecureDds, OnlyAPermittedParticipantsCommandReachesTheBox) {
  const std::string rogue = g_dir + "/rogue";
  const pid_t box = spawn("box_cmd", [] { return publisher(config(g_dir, "box"), 1, 5000, true); });
  const pid_t consumer =
      spawn("consumer_cmd", [] { return commander(config(g_dir, "consumer"), 1, 4000); });
  const pid_t intruder =
      spawn("intruder_cmd", [&] { return commander(config(rogue, "intruder"), 5, 4000); });
  const pid_t plain = spawn("plain_cmd", [] { return commander(config("", ""), 5, 4000); });
  Results b = collect("box_cmd", box), c = collect("consumer_cmd", consumer);
  Results i = collect("intruder_cmd", intruder), p = collect("plain_cmd", plain);
  EXPECT_EQ(c["matched"], 1) << "the permitted consumer never matched the box's reader";
  EXPECT_EQ(c["sent"], 1);
  EXPECT_EQ(i["created"], 1);
  EXPECT_EQ(i["matched"], 0) << "the box's reader matched a participant the CA never signed";
  EXPECT_EQ(p["matched"], 0) << "the box's reader matched an unauthenticated participant";
  EXPECT_EQ(b["commands"], 1) << "exactly the permitted consumer's one command";
}

}  // namespace
}  // namespace nasion::comms
