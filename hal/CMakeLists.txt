# hal/: devices and recordings (camera: live / recorded; gpio; usb; clock).
# May use tracking/core types only.
find_package(PkgConfig REQUIRED)
add_subdirectory(camera)
add_subdirectory(clock)
add_subdirectory(gpio)
add_subdirectory(usb)
