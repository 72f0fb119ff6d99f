// nasion bench budget: the appliance's budgets on the box (docs/architecture.md, section 9),
// measured from outside, as systemd sees the service. `nasion run --replay` runs as a child
// process on a cached 1080p protocol session, paced at 30 Hz, with NOTIFY_SOCKET pointing at this
// process; this process subscribes to HeadPose on DDS and samples the child's /proc files:
//   start-up: fork -> READY=1 on the notify socket, fork -> the first valid HeadPose received;
//   memory: VmRSS every 100 ms (at READY, at the first valid pose, over the steady state);
//   CPU: each thread's utime + stime (/proc/PID/task/TID/stat) over the steady state, as a share
//   of one core, by thread name (the thread table's names; Cyclone DDS's own threads by theirs).
// A second child (`--parts`) loads the parts BOOT loads, in a fresh process, one at a time, and
// prints each one's load time and RSS: the breakdown. Prints figures; never asserts on them.
#include <dirent.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "nasion/comms/Bus.hpp"
#include "nasion/firmware/Appliance.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/camera/OpenSource.hpp"

namespace nasion::cli {

namespace {

double nowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// A small /proc file, whole (no allocation but the string).
std::string readSmall(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  char buf[4096];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
}

// VmRSS of a process, MB (0 when it is gone).
double rssMb(const std::string& proc) {
  const std::string s = readSmall(proc + "/status");
  const std::size_t at = s.find("VmRSS:");
  return at == std::string::npos ? 0.0 : std::strtod(s.c_str() + at + 6, nullptr) / 1024.0;
}

// utime + stime of each thread, s, summed by thread name.
std::map<std::string, double> threadCpu(const std::string& proc) {
  std::map<std::string, double> out;
  DIR* d = ::opendir((proc + "/task").c_str());
  if (d == nullptr) return out;
  const double tick = static_cast<double>(::sysconf(_SC_CLK_TCK));
  while (const dirent* e = ::readdir(d)) {
    if (e->d_name[0] == '.') continue;
    const std::string s = readSmall(proc + "/task/" + e->d_name + "/stat");
    const std::size_t open = s.find('('), close = s.rfind(')');
    if (open == std::string::npos || close == std::string::npos || close < open) continue;
    // After "pid (comm) ": state is field 3; utime and stime are fields 14 and 15.
    const char* p = s.c_str() + close + 2;
    for (int field = 3; field < 14 && *p != '\0'; ++field) p = std::strchr(p, ' ') + 1;
    char* end = nullptr;
    const double ut = std::strtod(p, &end);
    const double st = std::strtod(end, nullptr);
    out[s.substr(open + 1, close - open - 1)] += (ut + st) / tick;
  }
  ::closedir(d);
  return out;
}

double totalCpu(const std::string& proc) {
  double s = 0;
  for (const auto& [thread, cpu] : threadCpu(proc)) s += cpu;
  return s;
}

pid_t spawn(const std::vector<std::string>& args, const char* notifySocket) {
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // This binary by its own path (exec'd as /proc/self/exe its main thread would be named "exe").
  char self[4096] = {};
  if (::readlink("/proc/self/exe", self, sizeof self - 1) <= 0) return -1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (notifySocket != nullptr) ::setenv("NOTIFY_SOCKET", notifySocket, 1);
    ::execv(self, argv.data());
    ::_exit(127);
  }
  return pid;
}

// The datagram socket the child's sd_notify writes to (abstract namespace: nothing on disk).
int notifySocket(std::string& name) {
  name = "@nasion-bench-budget-" + std::to_string(::getpid());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path + 1, name.c_str() + 1, name.size() - 1);
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size());
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), len) != 0) return -1;
  return fd;
}

struct RunFigures {
  double readyS = -1, firstValidS = -1, endS = 0;
  double rssReadyMb = 0, rssFirstMb = 0, rssMaxMb = 0;
  double cpuReadyS = 0, cpuFirstS = 0;         // the child's CPU time (all threads) by then
  std::vector<std::pair<double, double>> rss;  // (s since fork, MB)
  std::map<std::string, double> cpu0, cpu1;    // thread CPU at the steady state's ends
  double cpu0S = 0, cpu1S = 0;
  int exitStatus = -1;
};

// Runs `nasion run --replay SESSION --quiet` and watches it until it exits.
int watchAppliance(const std::string& session, int domain, RunFigures& f) {
  comms::DdsConfig dc;
  dc.domainId = static_cast<std::uint32_t>(domain);
  dc.cycloneConfig = "file://" NASION_SOURCE_DIR "/board/loopback/cyclonedds.xml";
  const comms::Topic topics[] = {comms::Topic::HeadPose};
  auto sub = comms::Subscriber::create(dc, topics);
  if (!sub.ok()) {
    std::fprintf(stderr, "nasion bench budget: %s\n", sub.error().message.c_str());
    return 1;
  }
  std::string name;
  const int fd = notifySocket(name);
  if (fd < 0) {
    std::fprintf(stderr, "nasion bench budget: cannot bind the notify socket\n");
    return 1;
  }
  std::vector<comms::Sample> samples(8);
  const double t0 = nowS();
  const pid_t pid =
      spawn({"nasion", "run", "--replay", session, "--quiet", "--domain", std::to_string(domain)},
            name.c_str());
  if (pid < 0) {
    ::close(fd);
    return 1;
  }
  const std::string proc = "/proc/" + std::to_string(pid);
  double nextSample = 0;
  for (;;) {
    auto got = (*sub)->take(samples, 10'000'000);
    const double t = nowS() - t0;
    for (std::size_t i = 0; got.ok() && i < *got; ++i) {
      if (f.firstValidS < 0 && samples[i].pose.valid) {
        f.firstValidS = t;
        f.rssFirstMb = rssMb(proc);
        f.cpuFirstS = totalCpu(proc);
      }
    }
    char msg[256];
    for (ssize_t n; (n = ::recv(fd, msg, sizeof msg - 1, 0)) > 0;) {
      msg[n] = '\0';
      if (f.readyS < 0 && std::strstr(msg, "READY=1") != nullptr) {
        f.readyS = t;
        f.rssReadyMb = rssMb(proc);
        f.cpuReadyS = totalCpu(proc);
      }
    }
    if (t >= nextSample) {
      nextSample = t + 0.1;
      const double mb = rssMb(proc);
      if (mb > 0) f.rss.emplace_back(t, mb);
      f.rssMaxMb = std::max(f.rssMaxMb, mb);
      // The steady state: from 3 s after the first valid pose to the last sample with the
      // track thread alive.
      if (f.firstValidS >= 0 && t >= f.firstValidS + 3.0) {
        auto cpu = threadCpu(proc);
        if (cpu.count("track") != 0) {
          if (f.cpu0.empty()) f.cpu0 = cpu, f.cpu0S = t;
          f.cpu1 = std::move(cpu), f.cpu1S = t;
        }
      }
    }
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      f.exitStatus = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
      f.endS = t;
      break;
    }
  }
  ::close(fd);
  return 0;
}

// The per-core ratio to a Raspberry Pi 5 (Cortex-A76, 2.4 GHz): sysbench 1.0.20's single-thread
// CPU test (`sysbench cpu --threads=1 run`, primes up to 10000) gives 2737.49 events/s on a Pi 5
// (leoncode.co.uk/articles/raspberry-pi-benchmarks, "Sysbench"). Here the same test runs for
// 10 s and its events are divided by its own CPU time (wait4's rusage), so that other load on
// this machine does not count. 0 when sysbench is not installed.
constexpr double kPi5SysbenchEventsPerS = 2737.49;

double sysbenchEventsPerCpuS() {
  int out[2];
  if (::pipe(out) != 0) return 0;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::close(out[0]);
    char* argv[] = {const_cast<char*>("sysbench"),    const_cast<char*>("cpu"),
                    const_cast<char*>("--threads=1"), const_cast<char*>("--time=10"),
                    const_cast<char*>("run"),         nullptr};
    ::execvp("sysbench", argv);
    ::_exit(127);
  }
  ::close(out[1]);
  std::string text;
  char buf[1024];
  for (ssize_t n; (n = ::read(out[0], buf, sizeof buf)) > 0;)
    text.append(buf, static_cast<std::size_t>(n));
  ::close(out[0]);
  int status = 0;
  rusage ru{};
  ::wait4(pid, &status, 0, &ru);
  const std::size_t at = text.find("total number of events:");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || at == std::string::npos) return 0;
  const double events = std::strtod(text.c_str() + at + 23, nullptr);
  const double cpuS = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                      static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
  return cpuS > 0 ? events / cpuS : 0;
}

void printCpu(const RunFigures& f) {
  const double wall = f.cpu1S - f.cpu0S;
  std::printf(
      "\n  CPU over the steady state (%.1f s, paced 30 Hz), share of one core per thread:\n", wall);
  double total = 0;
  std::vector<std::pair<double, std::string>> rows;
  for (const auto& [thread, s1] : f.cpu1) {
    const auto it = f.cpu0.find(thread);
    const double share = (s1 - (it == f.cpu0.end() ? 0.0 : it->second)) / std::max(wall, 1e-9);
    total += share;
    rows.emplace_back(share, thread);
  }
  std::sort(rows.rbegin(), rows.rend());
  const double here = sysbenchEventsPerCpuS();
  const double ratio = here > 0 ? here / kPi5SysbenchEventsPerS : 0;
  if (ratio > 0) {
    std::printf(
        "    per-core ratio to a Raspberry Pi 5: sysbench cpu (1 thread) %.0f events per "
        "CPU-second here / %.2f on a Pi 5 = %.2f\n",
        here, kPi5SysbenchEventsPerS, ratio);
  } else {
    std::printf("    (sysbench is not installed: no Raspberry Pi 5 estimate)\n");
  }
  std::printf("    %-16s %8s %12s\n", "thread", "here", "Pi 5 (est.)");
  for (const auto& [share, thread] : rows) {
    if (share >= 0.0005)
      std::printf("    %-16s %6.1f %% %10.1f %%\n", thread.c_str(), 100 * share,
                  100 * share * ratio);
  }
  std::printf("    %-16s %6.1f %% %10.1f %%  (threads under 0.05 %% not listed)\n", "all",
              100 * total, 100 * total * ratio);
}

void printRun(const RunFigures& f) {
  double lo = 1e9, hi = 0, first = 0, last = 0;
  int n = 0;
  for (const auto& [t, mb] : f.rss) {
    if (f.firstValidS < 0 || t < f.firstValidS + 3.0 || t > f.cpu1S) continue;
    if (n++ == 0) first = mb;
    last = mb, lo = std::min(lo, mb), hi = std::max(hi, mb);
  }
  std::printf(
      "\nnasion bench budget: `nasion run --replay` as a child process, 1080p MJPEG + NFOV depth, "
      "two devices, paced 30 Hz, this machine (exit %d after %.1f s)\n"
      "  %-52s %10s %10s\n"
      "  %-52s %8.2f s %10s\n"
      "  %-52s %8.2f s %10s\n"
      "  %-52s %7.1f MB %10s\n"
      "  %-52s %7.1f MB %10s\n"
      "  %-52s %7.1f MB %10s\n"
      "  %-52s %7.1f MB %10s\n"
      "  %-52s %7.1f MB %10s\n",
      f.exitStatus, f.endS, "figure", "measured", "target", "start -> READY=1 (sd_notify)",
      f.readyS, "<= 3 s", "start -> first valid HeadPose received on DDS", f.firstValidS, "<= 5 s",
      "RSS at READY", f.rssReadyMb, "-", "RSS at the first valid pose", f.rssFirstMb, "-",
      "RSS steady state: max", hi, "<= 400 MB", "RSS steady state: max - min", hi - lo, "flat",
      "RSS steady state: last - first sample", last - first, "flat");
  std::printf(
      "  (%d RSS samples over the steady state, 3 s after the first valid pose to the end)\n"
      "  CPU time the process used (all threads): %.2f s to READY, %.2f s to the first valid "
      "pose (on a loaded machine the wall times above stretch; these do not)\n",
      n, f.cpuReadyS, f.cpuFirstS);
  printCpu(f);
}

}  // namespace

// The parts BOOT loads, one at a time in this (fresh) process: load time and RSS after each.
int benchBudgetParts(const std::string& session) {
  // Wall time and this process's CPU time: on a loaded machine the CPU time is the figure.
  double cpu = firmware::cpuSeconds();
  const auto row = [&cpu](const char* what, double s, double mb, double before) {
    const double c = firmware::cpuSeconds();
    std::printf("  %-52s %8.3f s %8.3f s %7.1f MB %+8.1f MB\n", what, s, c - cpu, mb, mb - before);
    cpu = c;
  };
  const std::string self = "/proc/self";
  std::printf(
      "\nnasion bench budget: the parts BOOT loads, in a fresh process, one at a time\n"
      "  %-52s %10s %10s %10s %11s\n",
      "part", "load wall", "load CPU", "RSS", "added");
  double before = rssMb(self);
  row("the binary and its libraries (nothing loaded)", 0, before, 0);
  cpu = firmware::cpuSeconds();
  double t = nowS();
  auto det =
      landmarks::Detector::create(landmarks::kDefaultModel, landmarks::defaultBlazeFaceModel());
  if (!det.ok()) {
    std::fprintf(stderr, "nasion bench budget: %s\n", det.error().message.c_str());
    return 1;
  }
  row("landmark models (dlib 68-point + HOG, BlazeFace)", nowS() - t, rssMb(self), before);
  before = rssMb(self);
  t = nowS();
  std::unique_ptr<hal::CaptureSource> sources[2];
  for (int d = 0; d < 2; ++d) {
    hal::SourceSpec spec;
    spec.path = session + (d == 0 ? "/master.mkv" : "/subordinate.mkv");
    spec.poolDepth = 12;  // the appliance's
    auto s = hal::openCaptureSource(spec);
    if (!s.ok()) {
      std::fprintf(stderr, "nasion bench budget: %s\n", s.error().message.c_str());
      return 1;
    }
    sources[d] = std::move(s.value());
  }
  row("two recordings with their capture pools (12 each)", nowS() - t, rssMb(self), before);
  before = rssMb(self);
  t = nowS();
  comms::DdsConfig dc;
  dc.domainId = 81;
  dc.cycloneConfig = "file://" NASION_SOURCE_DIR "/board/loopback/cyclonedds.xml";
  auto pub = comms::Publisher::create(dc);
  if (!pub.ok()) {
    std::fprintf(stderr, "nasion bench budget: %s\n", pub.error().message.c_str());
    return 1;
  }
  row("Cyclone DDS: domain, participant, 7 writers", nowS() - t, rssMb(self), before);
  std::printf("  (pool pages count in RSS once written: the steady state's RSS includes them)\n");
  return 0;
}

int benchBudget(double durationS, const std::string& dir) {
  auto det = landmarks::Detector::create();
  if (!det.ok()) {
    std::fprintf(stderr, "nasion bench budget: %s\n", det.error().message.c_str());
    return 1;
  }
  auto session = protocolSession(dir, 0, durationS, *det.value());
  det.value().reset();
  if (!session.ok()) {
    std::fprintf(stderr, "nasion bench budget: %s\n", session.error().message.c_str());
    return 1;
  }
  std::fflush(stdout);
  const pid_t parts = spawn({"nasion", "bench", "budget", "--parts", *session}, nullptr);
  int status = 0;
  if (parts < 0 || ::waitpid(parts, &status, 0) != parts) return 1;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return 1;
  RunFigures f;
  if (watchAppliance(*session, 82, f) != 0) return 1;
  printRun(f);
  return f.exitStatus == 0 ? 0 : 1;
}

}  // namespace nasion::cli
