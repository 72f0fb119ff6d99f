// nasion bench igtl: the OpenIGTLink path as the appliance runs it (a publish thread offering poses
// to IgtlStage, the igtl thread of the thread table, the server on loopback), with two clients:
// the latency from a pose's publication (offer()) to its TRANSFORM read by each client, p50/p99,
// at 30 Hz and at 1 kHz, and the igtl thread's CPU at 30 Hz. Prints figures only.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include "BenchSupport.hpp"
#include "nasion/firmware/IgtlStage.hpp"
#include "nasion/firmware/Threads.hpp"

namespace nasion::cli {

namespace {

using firmware::monotonicNs;

std::int64_t threadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// A client: reads the stream, and for each TRANSFORM whose stamp says pose k, when it arrived.
struct Client {
  int fd = -1;
  std::vector<std::int64_t> arrivedNs;  // by pose number; 0: not (yet) received
};

void readClient(Client& c, const std::atomic<bool>& stop) {
  std::vector<std::uint8_t> buf(1 << 20);
  std::size_t have = 0;
  while (!stop.load()) {
    pollfd p{c.fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    const ssize_t n = ::recv(c.fd, buf.data() + have, buf.size() - have, 0);
    if (n <= 0) return;
    const std::int64_t at = monotonicNs();
    have += static_cast<std::size_t>(n);
    std::size_t off = 0;
    while (have - off >= comms::kIgtlHeaderBytes) {
      std::uint64_t body = 0, stamp = 0;
      for (int i = 0; i < 8; ++i) {
        body = (body << 8) | buf[off + 42 + static_cast<std::size_t>(i)];
        stamp = (stamp << 8) | buf[off + 34 + static_cast<std::size_t>(i)];
      }
      if (have - off < comms::kIgtlHeaderBytes + body) break;
      if (std::memcmp(&buf[off + 2], "TRANSFORM", 9) == 0) {
        // The bench stamps pose k at (k + 1) µs of wall time.
        const std::int64_t k = (comms::igtlTimestampNs(stamp) + 500) / 1000 - 1;
        if (k >= 0 && static_cast<std::size_t>(k) < c.arrivedNs.size())
          c.arrivedNs[static_cast<std::size_t>(k)] = at;
      }
      off += comms::kIgtlHeaderBytes + static_cast<std::size_t>(body);
    }
    std::memmove(buf.data(), buf.data() + off, have - off);
    have -= off;
  }
}

double pct(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

// Offers `count` poses at `hz` from this thread (the publish thread's part) starting at pose
// `first`; returns each one's publication time.
void publish(firmware::IgtlStage& stage, long first, long count, double hz,
             std::vector<std::int64_t>& publishedNs) {
  comms::HeadPoseMsg m;
  m.valid = true;
  m.status = comms::TrackingStatus::Tracking;
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / hz));
  auto next = std::chrono::steady_clock::now();
  for (long k = first; k < first + count; ++k) {
    m.hostWallNs = (k + 1) * 1000;
    m.ref_T_head = core::Se3(core::Quat::Identity(), core::Vec3(static_cast<double>(k), 0, 600));
    publishedNs[static_cast<std::size_t>(k)] = monotonicNs();
    stage.offer(m, comms::PipelineState::Tracking, false, "");
    next += period;
    std::this_thread::sleep_until(next);
  }
}

void report(const char* phase, const std::vector<Client>& clients,
            const std::vector<std::int64_t>& publishedNs, long first, long count) {
  std::vector<double> us;
  long lost = 0;
  for (const Client& c : clients) {
    for (long k = first; k < first + count; ++k) {
      const std::int64_t a = c.arrivedNs[static_cast<std::size_t>(k)];
      if (a == 0) {
        ++lost;
        continue;
      }
      us.push_back(static_cast<double>(a - publishedNs[static_cast<std::size_t>(k)]) / 1e3);
    }
  }
  const double p50 = pct(us, 0.5), p99 = pct(us, 0.99);
  std::printf(
      "  %s: %zu TRANSFORMs to %zu clients (%ld missing): publication -> client p50 %.1f us, "
      "p99 %.1f us, max %.1f us (targets p50 <= 500 us, p99 <= 2000 us)\n",
      phase, us.size(), clients.size(), lost, p50, p99, us.empty() ? 0.0 : us.back());
}

}  // namespace

int benchIgtl(long poses) {
  comms::IgtlConfig cfg;
  cfg.port = 0;
  cfg.bindAddress = "127.0.0.1";
  auto server = comms::IgtlServer::create(cfg);
  if (!server.ok())
    return std::fprintf(stderr, "bench igtl: %s\n", server.error().message.c_str()), 1;
  firmware::IgtlStage stage(server->get());
  const long fastPoses = 2000;
  std::vector<std::int64_t> publishedNs(static_cast<std::size_t>(poses + fastPoses), 0);
  std::vector<Client> clients(2);
  for (Client& c : clients) {
    c.arrivedNs.assign(publishedNs.size(), 0);
    c.fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons((*server)->port());
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(c.fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)
      return std::fprintf(stderr, "bench igtl: connect: %s\n", std::strerror(errno)), 1;
  }
  std::printf(
      "nasion bench igtl: OpenIGTLink TRANSFORM on loopback, IgtlStage on the igtl thread, "
      "2 clients\n");
  std::atomic<bool> publishDone{false}, stopClients{false};
  std::atomic<std::int64_t> igtlCpuNs{0}, igtlWallNs{0};
  std::atomic<bool> measureCpu{false};
  const board::BoardSpec& board = *board::findBoard("loopback");
  std::thread igtl = firmware::startThread(firmware::ThreadId::Igtl, board, [&] {
    // run(), with the CPU time of the 30 Hz phase measured on the thread itself.
    std::int64_t cpu0 = 0, wall0 = 0;
    bool measuring = false;
    while (!(publishDone.load())) {
      stage.step(50);  // as IgtlStage::run()
      if (measureCpu.load() != measuring) {
        measuring = !measuring;
        if (measuring) {
          cpu0 = threadCpuNs();
          wall0 = monotonicNs();
        } else {
          igtlCpuNs.store(threadCpuNs() - cpu0);
          igtlWallNs.store(monotonicNs() - wall0);
        }
      }
    }
    stage.step(0);
  });
  std::vector<std::thread> readers;
  readers.reserve(clients.size());
  for (Client& c : clients)
    readers.emplace_back([&c, &stopClients] { readClient(c, stopClients); });
  for (int i = 0; i < 200 && (*server)->clients() < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));

  measureCpu.store(true);
  publish(stage, 0, poses, 30.0, publishedNs);
  measureCpu.store(false);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  report("30 Hz", clients, publishedNs, 0, poses);
  const double cpuPct = 100.0 * static_cast<double>(igtlCpuNs.load()) /
                        std::max<double>(1.0, static_cast<double>(igtlWallNs.load()));
  std::printf("  30 Hz: igtl thread CPU %.3f %% of a core over %.1f s (target <= 1 %%)\n", cpuPct,
              static_cast<double>(igtlWallNs.load()) * 1e-9);
  publish(stage, poses, fastPoses, 1000.0, publishedNs);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  report("1 kHz", clients, publishedNs, poses, fastPoses);
  std::printf("  queue drops %llu, clients dropped slow %llu\n",
              static_cast<unsigned long long>(stage.queueDrops()),
              static_cast<unsigned long long>((*server)->counters().slowDropped));
  publishDone.store(true);
  igtl.join();
  stopClients.store(true);
  for (std::thread& t : readers) t.join();
  for (Client& c : clients) ::close(c.fd);
  return 0;
}

}  // namespace nasion::cli
