# hal/gpio/sim: simulated lines for tests and replays (no libgpiod needed).
nasion_add_library(hal_gpio_sim SOURCES src/SimBackend.cpp src/SimMirror.cpp PUBLIC_DEPS nasion::hal_gpio)
nasion_add_unit_test(hal.gpio_sim SOURCES test/SimTest.cpp LIBS nasion::hal_gpio_sim nasion::hal_gpio_backends)
