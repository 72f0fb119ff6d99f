#include "nasion/sim/session/Session.hpp"

#include <gtest/gtest.h>

namespace nasion::sim {
namespace {

TEST(Session, ValidationNamesTheOption) {
  SessionOptions o;
  o.outDir = "/tmp/x";
  EXPECT_TRUE(validate(o).ok());
  o.distanceMm = 1200;
  ASSERT_FALSE(validate(o).ok());
  EXPECT_NE(validate(o).error().message.find("--distance-mm"), std::string::npos);
  o.distanceMm = 700;
  o.sensor.jpegQuality = 0;
  EXPECT_NE(validate(o).error().message.find("--jpeg-quality"), std::string::npos);
  o.sensor.jpegQuality = 90;
  o.drops.push_back({1, 2.0, -1.0});
  EXPECT_NE(validate(o).error().message.find("--drop"), std::string::npos);
}

}  // namespace
}  // namespace nasion::sim
