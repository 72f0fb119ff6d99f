add_executable(nasion Main.cpp Inspect.cpp Echo.cpp Bench.cpp BenchCamera.cpp)
target_link_libraries(nasion PRIVATE nasion::tracking_core nasion::hal_camera_recorded nasion::hal_camera_jpeg nasion::comms_dds
  nlohmann_json::nlohmann_json)
target_compile_options(nasion PRIVATE ${NASION_WARNINGS})

nasion_add_unit_test(firmware.cli SOURCES CliTest.cpp LIBS nlohmann_json::nlohmann_json
  ARGS $<TARGET_FILE:nasion>)
