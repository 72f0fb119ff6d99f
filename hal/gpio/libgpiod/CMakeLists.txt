# hal/gpio/libgpiod: GPIO lines through Debian's libgpiod 1.6 (the v1 API).
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
nasion_add_library(hal_gpio_libgpiod SOURCES src/LibgpiodBackend.cpp
  PUBLIC_DEPS nasion::hal_gpio PRIVATE_DEPS PkgConfig::GPIOD)
nasion_add_unit_test(hal.gpio_libgpiod SOURCES test/LibgpiodTest.cpp
  LIBS nasion::hal_gpio_libgpiod nasion::hal_gpio_backends)
