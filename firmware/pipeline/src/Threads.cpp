#include "nasion/firmware/Threads.hpp"

#include <pthread.h>
#include <sched.h>

#include <functional>

namespace nasion::firmware {

std::thread startThread(ThreadId id, const board::BoardSpec& board, std::function<void()> body) {
  const board::CpuAssignment at = board::placement(board, id);
  const char* name = threadName(id);
  return std::thread([at, name, body = std::move(body)] {
    pthread_setname_np(pthread_self(), name);
    if (at.cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(at.cpu, &set);
      (void)pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    }
    if (at.priority > 0) {
      sched_param p{};
      p.sched_priority = at.priority;
      (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);  // needs CAP_SYS_NICE
    }
    body();
  });
}

}  // namespace nasion::firmware
