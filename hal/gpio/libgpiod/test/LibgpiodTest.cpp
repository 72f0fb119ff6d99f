// The libgpiod backend against the real library. This machine has no GPIO chip, so the "missing
// line" case runs only where one exists; the missing-chip case runs everywhere.
#include <gtest/gtest.h>
#include <unistd.h>

#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Libgpiod.hpp"

namespace nasion::hal::gpio {
namespace {

TEST(Libgpiod, AMissingChipIsAClearError) {
  const auto b = openLibgpiod("gpiochip-does-not-exist");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("gpio: chip 'gpiochip-does-not-exist' not found"),
            std::string::npos)
      << b.error().message;
}

TEST(Libgpiod, TheFactoryOpensTheNamedChip) {
  const auto b = openBackend(BackendKind::Libgpiod, "gpiochip-does-not-exist", {});
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("gpiochip-does-not-exist"), std::string::npos);
}

TEST(Libgpiod, AMissingLineIsAClearError) {
  if (access("/dev/gpiochip0", F_OK) != 0) GTEST_SKIP() << "no /dev/gpiochip0 on this machine";
  auto b = openLibgpiod("gpiochip0");
  ASSERT_TRUE(b.ok()) << b.error().message;
  const auto line = (*b)->requestInput("NASION_NO_SUCH_LINE", Edge::Rising);
  ASSERT_FALSE(line.ok());
  EXPECT_NE(line.error().message.find("line 'NASION_NO_SUCH_LINE': no such line"),
            std::string::npos);
}

}  // namespace
}  // namespace nasion::hal::gpio
