# hal/camera: the capture-source interface, captures, the frame pool, and the backends.
nasion_add_library(hal_camera
  SOURCES src/Camera.cpp src/FramePool.cpp src/CapturePairer.cpp
  PUBLIC_DEPS nasion::tracking_core)

nasion_add_unit_test(hal.frame_pool SOURCES test/FramePoolTest.cpp LIBS nasion::hal_camera)
nasion_add_unit_test(hal.capture_pairer SOURCES test/CapturePairerTest.cpp LIBS nasion::hal_camera)

add_subdirectory(mkv)
add_subdirectory(jpeg)
add_subdirectory(recorded)
add_subdirectory(k4a)
add_subdirectory(sources)
