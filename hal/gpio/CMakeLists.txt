# hal/gpio: TMS trigger input, interlock, status LED and sync output. The logic (trigger filter,
# interlock, LED and sync patterns, pose at pulse, pulse log) is backend-free; backends are
# libgpiod (v1 API) and sim.
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
nasion_add_library(hal_gpio
  SOURCES src/Trigger.cpp src/Interlock.cpp src/PulsePose.cpp sim/src/SimBackend.cpp
          libgpiod/src/LibgpiodBackend.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::hal_clock
  PRIVATE_DEPS PkgConfig::GPIOD)

nasion_add_unit_test(hal.gpio SOURCES test/TriggerTest.cpp test/InterlockTest.cpp test/PulsePoseTest.cpp
  test/LibgpiodTest.cpp LIBS nasion::hal_gpio)
