// IgtlStage: the publish thread's offer() (bounded, allocation-free, drops counted) and the igtl
// thread's step() to a client on loopback, with the capture's wall-clock time in each header.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <vector>

#include "AllocationCounter.hpp"
#include "nasion/firmware/IgtlStage.hpp"

namespace nasion::firmware {
namespace {

// The (type, time stamp in ns) of each whole message in a protocol-2 byte stream.
struct Header {
  std::string type;
  std::int64_t stampNs;
};
std::vector<Header> headers(const std::vector<std::uint8_t>& b) {
  std::vector<Header> out;
  std::size_t at = 0;
  const auto u64 = [&](std::size_t o) {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v = (v << 8) | b[o + static_cast<std::size_t>(i)];
    return v;
  };
  while (b.size() - at >= comms::kIgtlHeaderBytes) {
    const std::uint64_t body = u64(at + 42);
    if (b.size() - at < comms::kIgtlHeaderBytes + body) break;
    out.push_back({std::string(reinterpret_cast<const char*>(&b[at + 2]),
                               ::strnlen(reinterpret_cast<const char*>(&b[at + 2]), 12)),
                   comms::igtlTimestampNs(u64(at + 34))});
    at += comms::kIgtlHeaderBytes + body;
  }
  return out;
}

TEST(IgtlStage, CaptureTimesOnTheWallClockAndBoundedOffers) {
  comms::IgtlConfig cfg;
  cfg.port = 0;
  cfg.bindAddress = "127.0.0.1";
  auto server = comms::IgtlServer::create(cfg);
  ASSERT_TRUE(server.ok()) << server.error().message;
  IgtlStage stage(server->get());
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons((*server)->port());
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  for (int i = 0; i < 100 && (*server)->clients() == 0; ++i) stage.step(5);
  ASSERT_EQ((*server)->clients(), 1u);

  // The poses were captured 20 ms, 19 ms, ... ago on the monotonic clock.
  const std::int64_t mono0 = monotonicNs(), wall0 = wallNs();
  std::vector<comms::HeadPoseMsg> poses(80);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i].hostMonotonicNs = mono0 - 20'000'000 + static_cast<std::int64_t>(i) * 250'000;
    poses[i].valid = i % 10 != 9;
    poses[i].status =
        poses[i].valid ? comms::TrackingStatus::Tracking : comms::TrackingStatus::Lost;
  }
  std::uint64_t allocations = 0;
  {
    nasion::test::AllocationScope scope;
    for (const comms::HeadPoseMsg& p : poses) stage.offer(p, PipelineState::Tracking, false, "");
    allocations = scope.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(stage.queueDrops(), poses.size() - IgtlQueue::capacity());  // nobody drained it

  std::vector<std::uint8_t> bytes;
  std::uint8_t buf[4096];
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (headers(bytes).size() < IgtlQueue::capacity() && std::chrono::steady_clock::now() < end) {
    stage.step(1);
    const ssize_t n = ::recv(fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n > 0) bytes.insert(bytes.end(), buf, buf + n);
  }
  const std::vector<Header> h = headers(bytes);
  ASSERT_EQ(h.size(), IgtlQueue::capacity());
  for (std::size_t i = 0; i < h.size(); ++i) {
    EXPECT_EQ(h[i].type, poses[i].valid ? "TRANSFORM" : "STATUS") << i;
    const std::int64_t expected = wall0 - (mono0 - poses[i].hostMonotonicNs);
    EXPECT_LT(std::llabs(h[i].stampNs - expected), 2'000'000) << i;  // the two clocks read apart
  }
  ::close(fd);
}

TEST(IgtlStage, CaptureWallTimeIsTheHostWallTimeWhenThePoseHasOne) {
  comms::HeadPoseMsg p;
  p.hostMonotonicNs = 1'000;
  EXPECT_EQ(IgtlStage::captureWallNs(p, 5'000, 1'000'000), 996'000);
  p.hostWallNs = 42;
  EXPECT_EQ(IgtlStage::captureWallNs(p, 5'000, 1'000'000), 42);
  IgtlStage off(nullptr);
  EXPECT_FALSE(off.enabled());
  off.offer(p, PipelineState::Tracking, false, "");  // no server: nothing, no drop
  EXPECT_EQ(off.queueDrops(), 0u);
}

}  // namespace
}  // namespace nasion::firmware
