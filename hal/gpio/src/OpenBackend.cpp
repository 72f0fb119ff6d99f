#include <cstdlib>

#include "nasion/hal/gpio/Gpio.hpp"
#include "nasion/hal/gpio/Libgpiod.hpp"
#include "nasion/hal/gpio/Sim.hpp"

namespace nasion::hal::gpio {

core::Expected<std::unique_ptr<Backend>> openBackend(BackendKind kind, const std::string& chip,
                                                     const std::vector<std::string>& simLines) {
  switch (kind) {
    case BackendKind::None:
      return std::unique_ptr<Backend>();
    case BackendKind::Sim: {
      auto sim = std::make_unique<SimBackend>(simLines);
      // Tests watch the lines from another process (SimMirror.hpp); nothing else sets this.
      if (const char* mirror = std::getenv(kSimMirrorEnv); mirror && *mirror) {
        if (auto s = sim->mirrorTo(mirror); !s.ok()) return s.error();
      }
      return std::unique_ptr<Backend>(std::move(sim));
    }
    case BackendKind::Libgpiod:
      return openLibgpiod(chip);
  }
  return core::makeError("gpio: unknown backend");
}

}  // namespace nasion::hal::gpio
