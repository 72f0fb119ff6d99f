# hal/usb: Azure Kinect discovery and hotplug on libusb-1.0.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
nasion_add_library(hal_usb SOURCES src/Kinects.cpp PUBLIC_DEPS nasion::tracking_core PRIVATE_DEPS PkgConfig::LIBUSB)

if(NASION_TESTS)
  # Two Kinects described by umockdev: the test runs under umockdev-wrapper, which makes libusb
  # see the mocked sysfs, device nodes and uevents.
  pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
  find_program(UMOCKDEV_WRAPPER umockdev-wrapper REQUIRED)
  nasion_add_unit_test(hal.usb SOURCES test/KinectsTest.cpp LIBS nasion::hal_usb PkgConfig::UMOCKDEV
    WRAPPER ${UMOCKDEV_WRAPPER})
  if(NASION_SANITIZE OR NASION_FUZZ)
    # umockdev's preload library comes before the ASan runtime in the library list.
    set_tests_properties(unit.hal.usb PROPERTIES ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0")
  endif()
endif()
