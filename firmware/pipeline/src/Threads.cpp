#include "nasion/firmware/Threads.hpp"

#include <pthread.h>
#include <sched.h>

#include <functional>

namespace nasion::firmware {

std::thread startThread(ThreadId id, std::function<void()> body, const ThreadSpec* placement) {
  ThreadSpec spec = kThreads[static_cast<std::size_t>(id)];
  if (placement != nullptr) {
    spec.priority = placement->priority;
    spec.cpu = placement->cpu;
  }
  return std::thread([spec, body = std::move(body)] {
    pthread_setname_np(pthread_self(), spec.name);
    if (spec.cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(spec.cpu, &set);
      (void)pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    }
    if (spec.priority > 0) {
      sched_param p{};
      p.sched_priority = spec.priority;
      (void)pthread_setschedparam(pthread_self(), SCHED_FIFO,
                                  &p);  // needs CAP_SYS_NICE; else normal
    }
    body();
  });
}

}  // namespace nasion::firmware
