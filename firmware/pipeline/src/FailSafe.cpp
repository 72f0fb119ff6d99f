#include "nasion/firmware/FailSafe.hpp"

#include <signal.h>

#include <csignal>
#include <ctime>

namespace nasion::firmware::failsafe {

namespace {

std::atomic<hal::gpio::OutputLine*> g_interlock{nullptr};
std::atomic<hal::gpio::OutputLine*> g_heartbeat{nullptr};
std::atomic<std::atomic<bool>*> g_stop{nullptr};
std::atomic<int> g_trippedBy{0};
static_assert(std::atomic<hal::gpio::OutputLine*>::is_always_lock_free);
static_assert(std::atomic<int>::is_always_lock_free);

constexpr int kCrashes[] = {SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL};
constexpr int kStops[] = {SIGHUP, SIGINT, SIGTERM};

void linesLow() noexcept {
  if (hal::gpio::OutputLine* l = g_interlock.load()) (void)l->set(false);
  if (hal::gpio::OutputLine* l = g_heartbeat.load()) (void)l->set(false);
}

// The gpio thread reads tripped() before it drives the interlock high (GpioStage::drive); one that
// read it just before the trip could still write high after linesLow(). Held for 1 ms, then low
// again: that write has landed by then (a few microseconds), and is undone before the process ends.
void holdLow() noexcept {
  linesLow();
  timespec t0{}, t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t0);
  do {
    ::clock_gettime(CLOCK_MONOTONIC, &t);
  } while ((t.tv_sec - t0.tv_sec) * 1'000'000'000L + (t.tv_nsec - t0.tv_nsec) < 1'000'000L);
  linesLow();
}

void onCrash(int sig) {
  g_trippedBy.store(sig);  // first: from here on the gpio thread holds the lines low
  holdLow();
  // Default action, re-raised: the core dump and the exit status say what happened.
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  (void)sigaction(sig, &dfl, nullptr);
  (void)raise(sig);
}

void onStop(int sig) {
  g_trippedBy.store(sig);
  linesLow();
  if (std::atomic<bool>* s = g_stop.load()) s->store(true);
}

void install(int sig, void (*handler)(int)) noexcept {
  struct sigaction sa {};
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  // SA_NODEFER: a crash inside the handler re-enters with the default action already set.
  sa.sa_flags = SA_NODEFER;
  (void)sigaction(sig, &sa, nullptr);
}

}  // namespace

void installHandlers(std::atomic<bool>* stop) noexcept {
  g_stop.store(stop);
  for (int s : kCrashes) install(s, onCrash);
  for (int s : kStops) install(s, onStop);
}

void arm(hal::gpio::OutputLine* interlock, hal::gpio::OutputLine* heartbeat) noexcept {
  g_trippedBy.store(0);
  g_interlock.store(interlock);
  g_heartbeat.store(heartbeat);
}

void disarm() noexcept {
  g_interlock.store(nullptr);
  g_heartbeat.store(nullptr);
}

bool tripped() noexcept {
  return g_trippedBy.load() != 0;
}

int trippedBy() noexcept {
  return g_trippedBy.load();
}

}  // namespace nasion::firmware::failsafe
