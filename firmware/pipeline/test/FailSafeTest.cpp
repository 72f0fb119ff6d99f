// The fail-safe signal path, in a child process each: the interlock (a simulated line in memory
// the parent can read after the child is gone) is high, a signal arrives, and the line must be
// low when the child has died or stopped.
#include "nasion/firmware/FailSafe.hpp"

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <new>

#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::firmware {
namespace {

// Two simulated lines in memory shared with the child (the stand-in for the GPIO chip's state,
// which outlives the process).
struct SharedLines {
  SharedLines() {
    void* p =
        ::mmap(nullptr, sizeof(Lines), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    lines = p == MAP_FAILED ? nullptr : new (p) Lines;
  }
  ~SharedLines() {
    if (lines) ::munmap(lines, sizeof(Lines));
  }
  struct Lines {
    hal::gpio::SimOutput interlock, heartbeat;
  };
  Lines* lines = nullptr;
};

// Forks; the child arms the lines, drives them high and raises `sig`. Returns the wait status.
int runChild(SharedLines& s, int sig, bool* stoppedInOrder) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::atomic<bool> stop{false};
    failsafe::installHandlers(&stop);
    failsafe::arm(&s.lines->interlock, &s.lines->heartbeat);
    (void)s.lines->interlock.set(true);
    (void)s.lines->heartbeat.set(true);
    (void)::raise(sig);
    // Only a stop signal comes back here: the appliance would now end in order.
    ::_exit(stop.load() && failsafe::tripped() && failsafe::trippedBy() == sig ? 42 : 1);
  }
  int status = 0;
  (void)::waitpid(pid, &status, 0);
  if (stoppedInOrder) *stoppedInOrder = WIFEXITED(status) && WEXITSTATUS(status) == 42;
  return status;
}

TEST(FailSafe, ACrashDrivesTheInterlockLowThenDiesOfItsSignal) {
  for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) {
    SharedLines s;
    ASSERT_NE(s.lines, nullptr);
    const int status = runChild(s, sig, nullptr);
    ASSERT_TRUE(WIFSIGNALED(status)) << "signal " << sig << ": re-raised with its default action";
    EXPECT_EQ(WTERMSIG(status), sig);
    EXPECT_FALSE(s.lines->interlock.level()) << "signal " << sig;
    EXPECT_FALSE(s.lines->heartbeat.level()) << "signal " << sig;
    EXPECT_GE(s.lines->interlock.writes(), 2u) << "high, then low from the handler";
  }
}

TEST(FailSafe, AStopSignalDrivesTheInterlockLowAndAsksForAnOrderlyEnd) {
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    SharedLines s;
    ASSERT_NE(s.lines, nullptr);
    bool inOrder = false;
    runChild(s, sig, &inOrder);
    EXPECT_TRUE(inOrder) << "signal " << sig << ": the stop flag set, the trip latched";
    EXPECT_FALSE(s.lines->interlock.level()) << "signal " << sig;
  }
}

TEST(FailSafe, ArmingForgetsAnEarlierRunsTrip) {
  hal::gpio::SimOutput line;
  failsafe::arm(&line, nullptr);
  EXPECT_FALSE(failsafe::tripped());
  failsafe::disarm();
}

}  // namespace
}  // namespace nasion::firmware
