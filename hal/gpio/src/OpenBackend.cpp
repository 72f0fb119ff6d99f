#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Libgpiod.hpp"
#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::hal::gpio {

core::Expected<std::unique_ptr<Backend>> openBackend(BackendKind kind, const std::string& chip,
                                                     const std::vector<std::string>& simLines) {
  switch (kind) {
    case BackendKind::None:
      return std::unique_ptr<Backend>();
    case BackendKind::Sim:
      return std::unique_ptr<Backend>(std::make_unique<SimBackend>(simLines));
    case BackendKind::Libgpiod:
      return openLibgpiod(chip);
  }
  return core::makeError("gpio: unknown backend");
}

}  // namespace nasion::hal::gpio
