// The libgpiod backend (Debian's libgpiod 1.6, the v1 API): lines found by name on one chip.
#pragma once

#include <memory>
#include <string>

#include "nasion/hal/gpio/Gpio.hpp"

namespace nasion::hal::gpio {

// Opens a GPIO chip: by name ("gpiochip0"), number, label ("pinctrl-rp1") or path. Errors name
// the chip and, later, the line that is missing.
core::Expected<std::unique_ptr<Backend>> openLibgpiod(const std::string& chip,
                                                      const std::string& consumer = "nasion");

}  // namespace nasion::hal::gpio
