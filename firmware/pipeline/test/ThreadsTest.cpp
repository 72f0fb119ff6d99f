#include "nasion/firmware/Threads.hpp"

#include <gtest/gtest.h>
#include <pthread.h>

#include <set>
#include <string>

namespace nasion::firmware {
namespace {

TEST(Threads, OneRowPerThreadIdWithAUniqueName) {
  std::set<std::string> names;
  for (std::size_t i = 0; i < kThreads.size(); ++i) {
    EXPECT_EQ(static_cast<std::size_t>(kThreads[i].id), i);
    EXPECT_TRUE(names.insert(kThreads[i].name).second) << kThreads[i].name;
  }
  EXPECT_EQ(names.size(), board::kThreadCount);
}

TEST(Threads, EveryBoardPlacesEveryThread) {
  for (std::size_t b = 0; b < board::boardCount(); ++b) {
    const board::BoardSpec& spec = board::boardAt(b);
    for (const ThreadSpec& t : kThreads) {
      const board::CpuAssignment at = board::placement(spec, t.id);
      EXPECT_EQ(at.thread, t.id) << spec.name << " " << t.name;
      EXPECT_LT(at.cpu, spec.cpuCount) << spec.name << " " << t.name;
    }
  }
}

TEST(Threads, AStartedThreadCarriesItsTableName) {
  std::string name;
  std::thread t = startThread(ThreadId::Publish, *board::findBoard("loopback"), [&] {
    char buf[16] = {};
    pthread_getname_np(pthread_self(), buf, sizeof buf);
    name = buf;
  });
  t.join();
  EXPECT_EQ(name, "publish");
}

}  // namespace
}  // namespace nasion::firmware
