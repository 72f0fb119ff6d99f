// The simulated backend: lines by name, outputs that go low on release, and the edge sink a replay
// feeds the trigger line through.
#include <gtest/gtest.h>

#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Sim.hpp"
#include "nasion/hal/gpio/SimMirror.hpp"

#include <cstdio>
#include <fstream>

namespace nasion::hal::gpio {
namespace {

TEST(SimBackend, LinesExistByName) {
  SimBackend sim({"TMS_TRIGGER", "INTERLOCK"});
  EXPECT_TRUE(sim.requestInput("TMS_TRIGGER", Edge::Rising).ok());
  auto out = sim.requestOutput("INTERLOCK");
  ASSERT_TRUE(out.ok());
  EXPECT_FALSE((*out)->level());  // outputs start low
  EXPECT_NE(sim.output("INTERLOCK"), nullptr);
  const auto missing = sim.requestOutput("LED");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("'LED'"), std::string::npos);
}

TEST(SimBackend, AReleasedOutputIsDrivenLowAndStaysInspectable) {
  SimBackend sim({"INTERLOCK"});
  {
    auto out = sim.requestOutput("INTERLOCK");
    ASSERT_TRUE(out.ok());
    ASSERT_TRUE((*out)->set(true));
    EXPECT_TRUE(sim.output("INTERLOCK")->level());
  }
  ASSERT_NE(sim.output("INTERLOCK"), nullptr);
  EXPECT_FALSE(sim.output("INTERLOCK")->level());
}

TEST(SimBackend, AnInputIsFedThroughItsEdgeSink) {
  SimBackend sim({"TMS_TRIGGER", "INTERLOCK"});
  Backend& backend = sim;
  auto in = backend.requestInput("TMS_TRIGGER", Edge::Both);
  ASSERT_TRUE(in.ok());
  EdgeSink* sink = backend.edgeSink("TMS_TRIGGER");
  ASSERT_NE(sink, nullptr);
  EXPECT_EQ(backend.edgeSink("NO_SUCH_LINE"), nullptr);
  sink->inject({100, true});
  sink->inject({200, false});
  EdgeEvent e[4];
  ASSERT_EQ((*in)->read(e), 2u);
  EXPECT_EQ(e[0].kernelNs, 100);
  EXPECT_TRUE(e[0].rising);
  EXPECT_FALSE(e[1].rising);
}

TEST(SimBackend, TheFactoryMakesItWithTheNamedLines) {
  auto b = openBackend(BackendKind::Sim, "", {"TMS_TRIGGER"});
  ASSERT_TRUE(b.ok());
  ASSERT_NE(b.value(), nullptr);
  EXPECT_TRUE((*b)->requestInput("TMS_TRIGGER", Edge::Rising).ok());
  EXPECT_FALSE((*b)->requestOutput("LED").ok());
  auto none = openBackend(BackendKind::None, "", {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none.value(), nullptr);
}

TEST(SimMirror, AnotherMappingSeesEveryWriteAndTheLevelLeftBehind) {
  const std::string path = ::testing::TempDir() + "/nasion-sim-mirror";
  SimBackend sim({"INTERLOCK", "HEARTBEAT", "TMS_TRIGGER"});
  auto early = sim.requestOutput("HEARTBEAT");  // requested before the mirror: mirrored too
  ASSERT_TRUE(early.ok());
  ASSERT_TRUE(sim.mirrorTo(path).ok());
  auto out = sim.requestOutput("INTERLOCK");
  ASSERT_TRUE(out.ok());
  auto reader = SimMirror::open(path);  // as another process maps it
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  SimMirrorSlot* il = reader->slot("INTERLOCK");
  SimMirrorSlot* hb = reader->slot("HEARTBEAT");
  ASSERT_NE(il, nullptr);
  ASSERT_NE(hb, nullptr);
  EXPECT_EQ(reader->slot("LED"), nullptr);
  const std::int64_t before = monotonicNs();
  ASSERT_TRUE((*out)->set(true));
  EXPECT_EQ(il->level.load(), 1u);
  EXPECT_GE(il->changedNs.load(), before);
  const std::uint64_t changes = il->changes.load();
  ASSERT_TRUE((*out)->set(true));  // a write, not a change
  EXPECT_EQ(il->changes.load(), changes);
  EXPECT_EQ(il->writes.load(), 3u);  // low at request, high, high
  for (int i = 0; i < 10; ++i) ASSERT_TRUE((*early)->set(i % 2 == 0));
  EXPECT_EQ(hb->changes.load(), 10u);
  EXPECT_EQ(hb->level.load(), 0u);
  out->reset();  // released: driven low, and the mirror says so
  EXPECT_EQ(il->level.load(), 0u);
  std::remove(path.c_str());
}

TEST(SimMirror, AFileThatIsNotAMirrorIsRefusedByName) {
  const std::string path = ::testing::TempDir() + "/nasion-not-a-mirror";
  {
    std::ofstream f(path, std::ios::binary);
    f << "0123456789abcdefXXXXXXXX";
  }
  auto m = SimMirror::open(path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find(path), std::string::npos);
  EXPECT_NE(m.error().message.find("magic"), std::string::npos);
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << "NGP";
  }
  m = SimMirror::open(path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("shorter than its header"), std::string::npos);
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write("NGPIOSM1\x40\0\0\0\0\0\0\0", 16);  // 64 slots claimed in 16 bytes
  }
  m = SimMirror::open(path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("offset 8"), std::string::npos);
  EXPECT_FALSE(SimMirror::open(path + ".missing").ok());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace nasion::hal::gpio
