// The simulated backend: lines by name, outputs that go low on release, and the edge sink a replay
// feeds the trigger line through.
#include <gtest/gtest.h>

#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Sim.hpp"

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

}  // namespace
}  // namespace nasion::hal::gpio
