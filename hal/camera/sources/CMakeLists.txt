# hal/camera/sources: openCaptureSource(), the factory that picks a recorded or a live backend.
nasion_add_library(hal_camera_sources SOURCES src/OpenSource.cpp
  PUBLIC_DEPS nasion::hal_camera PRIVATE_DEPS nasion::hal_camera_recorded)
if(TARGET nasion_hal_camera_k4a)
  target_link_libraries(nasion_hal_camera_sources PRIVATE nasion::hal_camera_k4a)
  target_compile_definitions(nasion_hal_camera_sources PRIVATE NASION_HAVE_K4A=1)
else()
  target_compile_definitions(nasion_hal_camera_sources PRIVATE NASION_HAVE_K4A=0)
endif()
nasion_add_unit_test(hal.open_source SOURCES test/OpenSourceTest.cpp LIBS nasion::hal_camera_sources)
