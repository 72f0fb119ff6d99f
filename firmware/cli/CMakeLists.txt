# One command-line parser for every subcommand: CLI11 (Debian libcli11-dev, header-only).
find_package(CLI11 2.1 CONFIG REQUIRED)
nasion_find_opencv(core imgcodecs)  # calibrate: the image pairs
add_executable(nasion Main.cpp Cli.cpp Inspect.cpp Echo.cpp Landmarks.cpp Bench.cpp BenchCamera.cpp BenchDds.cpp BenchIgtl.cpp Synth.cpp BenchSynth.cpp Track.cpp TrackSession.cpp Eval.cpp TargetFigures.cpp BenchAccuracy.cpp BenchEnrollFit.cpp BenchPipeline.cpp BenchSpeed.cpp BenchBudget.cpp Run.cpp Calibrate.cpp Command.cpp Devices.cpp Record.cpp BenchRobustness.cpp BenchEnroll.cpp Enroll.cpp)
# Default paths of the demo and benchmarks (the loopback DDS profile, fixtures).
target_compile_definitions(nasion PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                          NASION_VERSION="${PROJECT_VERSION}")
target_link_libraries(nasion PRIVATE nasion::tracking_core nasion::hal_camera_recorded nasion::hal_camera_sources nasion::hal_camera_jpeg nasion::comms_dds
  nasion::tracking_landmarks nasion::sim_session nasion::firmware_session nasion::firmware_pipeline nasion::tracking_eval nasion::tracking_enroll nasion::tracking_calib nasion::hal_usb nasion::hal_camera_mkv OpenCV::imgcodecs
  nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_options(nasion PRIVATE ${NASION_WARNINGS})
install(TARGETS nasion RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

nasion_add_unit_test(firmware.cli SOURCES CliTest.cpp LIBS nlohmann_json::nlohmann_json OpenCV::imgcodecs OpenCV::imgproc OpenCV::core
  ARGS $<TARGET_FILE:nasion>)
if(TARGET test_firmware.cli)
  target_compile_definitions(test_firmware.cli PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
