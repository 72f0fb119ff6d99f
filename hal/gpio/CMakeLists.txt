# hal/gpio: TMS trigger input, interlock, status LED and sync output. The logic (trigger filter,
# interlock, LED and sync patterns, pose at pulse, pulse log) is backend-free; each backend is a
# library of its own (sim/ needs nothing, libgpiod/ needs libgpiod), and hal_gpio_backends holds
# the factory that picks one by configuration.
nasion_add_library(hal_gpio
  SOURCES src/Trigger.cpp src/Interlock.cpp src/PulsePose.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::hal_clock)
add_subdirectory(sim)
add_subdirectory(libgpiod)
nasion_add_library(hal_gpio_backends SOURCES src/OpenBackend.cpp
  PUBLIC_DEPS nasion::hal_gpio PRIVATE_DEPS nasion::hal_gpio_sim nasion::hal_gpio_libgpiod)

nasion_add_unit_test(hal.gpio SOURCES test/TriggerTest.cpp test/InterlockTest.cpp test/PulsePoseTest.cpp
  LIBS nasion::hal_gpio nasion::hal_gpio_sim)
