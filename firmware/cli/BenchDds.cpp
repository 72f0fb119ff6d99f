// nasion bench dds: HeadPose publish-to-receive latency between two processes over Cyclone DDS
// on loopback, and the highest sustained HeadPose rate. Prints figures only.
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "BenchSupport.hpp"
#include "nasion/comms/Bus.hpp"

namespace nasion::cli {

namespace {

using namespace nasion::comms;  // NOLINT(google-build-using-namespace)

constexpr std::uint64_t kRatePhase = 1'000'000;  // captureSequence offset of the rate phase

std::int64_t nowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int receiver(const DdsConfig& c, long latencySamples) {
  auto sub = Subscriber::create(c, std::vector<Topic>{Topic::HeadPose});
  if (!sub.ok()) return std::fprintf(stderr, "bench dds: %s\n", sub.error().message.c_str()), 1;
  std::vector<double> latencyUs;
  latencyUs.reserve(static_cast<std::size_t>(latencySamples));
  std::vector<Sample> batch(64);
  long rateCount = 0;
  std::int64_t rateFirst = 0, rateLast = 0, idleSince = nowNs();
  while (nowNs() - idleSince < 3'000'000'000) {
    auto n = (*sub)->take(batch, 100'000'000);
    if (!n.ok()) return 1;
    const std::int64_t at = nowNs();
    if (*n > 0) idleSince = at;
    for (std::size_t i = 0; i < *n; ++i) {
      const HeadPoseMsg& m = batch[i].pose;
      if (m.captureSequence >= kRatePhase) {
        if (rateCount++ == 0) rateFirst = at;
        rateLast = at;
      } else {
        latencyUs.push_back(static_cast<double>(at - m.publishMonotonicNs) / 1e3);
      }
    }
  }
  std::sort(latencyUs.begin(), latencyUs.end());
  auto pct = [&](double p) {
    return latencyUs.empty()
               ? 0.0
               : latencyUs[std::min(
                     latencyUs.size() - 1,
                     static_cast<std::size_t>(p * static_cast<double>(latencyUs.size())))];
  };
  std::printf("  latency phase: %zu of %ld poses received (best effort, 1 kHz)\n", latencyUs.size(),
              latencySamples);
  std::printf("  publish -> receive latency: p50 %.1f us, p99 %.1f us, max %.1f us\n", pct(0.5),
              pct(0.99), latencyUs.empty() ? 0.0 : latencyUs.back());
  const double span = static_cast<double>(rateLast - rateFirst) / 1e9;
  std::printf("  rate phase: %ld poses received, %.0f poses/s at the receiver\n", rateCount,
              span > 0 ? static_cast<double>(rateCount) / span : 0.0);
  return 0;
}

}  // namespace

int benchDds(long samples, const std::string& configPath, const std::string& securityDir) {
  DdsConfig c;
  c.domainId = 91;
  c.cycloneConfig = "file://" + configPath;
  c.rosMirror = false;
  c.security.enabled = !securityDir.empty();
  c.security.dir = securityDir;
  c.security.identity = "box";
  std::printf("nasion bench dds: HeadPose over Cyclone DDS on loopback, two processes (%s)%s%s\n",
              configPath.c_str(), securityDir.empty() ? "" : ", DDS Security from ",
              securityDir.c_str());
  if (c.security.enabled) {
    if (const std::string why = checkSecurity(c.security); !why.empty())
      return std::fprintf(stderr, "bench dds: %s\n", why.c_str()), 1;
  }
  std::fflush(stdout);
  const pid_t child = fork();
  if (child < 0) return 1;
  if (child == 0) {
    c.security.identity = "consumer";
    const int rc = receiver(c, samples);
    std::fflush(stdout);
    _exit(rc);
  }
  auto pub = Publisher::create(c);
  if (!pub.ok()) return std::fprintf(stderr, "bench dds: %s\n", pub.error().message.c_str()), 1;
  for (int i = 0; i < 500 && (*pub)->matchedReaders(Topic::HeadPose) == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  HeadPoseMsg m;
  m.valid = true;
  auto next = std::chrono::steady_clock::now();
  for (long k = 0; k < samples; ++k) {
    m.captureSequence = static_cast<std::uint64_t>(k);
    (void)(*pub)->publish(m);
    next += std::chrono::milliseconds(1);
    std::this_thread::sleep_until(next);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::int64_t t0 = nowNs();
  long published = 0;
  while (nowNs() - t0 < 2'000'000'000) {
    m.captureSequence = kRatePhase + static_cast<std::uint64_t>(published++);
    (void)(*pub)->publish(m);
  }
  const double s = static_cast<double>(nowNs() - t0) / 1e9;
  std::printf("  rate phase: %ld poses published in %.2f s, %.0f poses/s (one thread)\n", published,
              s, static_cast<double>(published) / s);
  std::fflush(stdout);
  int status = 0;
  waitpid(child, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

}  // namespace nasion::cli
