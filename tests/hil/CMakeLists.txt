# hil: synthetic sessions replayed through the real playback, pairing, decode and tracker.
nasion_add_unit_test(tracking SOURCES TrackingTest.cpp LABEL hil TIMEOUT 900
  LIBS nasion::firmware_pipeline nasion::sim_session nasion::hal_camera_recorded nasion_test_alloc)
nasion_add_unit_test(run SOURCES RunTest.cpp LABEL hil TIMEOUT 600
  LIBS nasion::sim_session nasion::tracking_eval ARGS $<TARGET_FILE:nasion>)
if(TARGET test_run)
  target_compile_definitions(test_run PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
nasion_add_unit_test(appliance SOURCES ApplianceTest.cpp LABEL hil TIMEOUT 900
  LIBS nasion::firmware_pipeline nasion::sim_session nasion::hal_gpio_sim nasion_test_alloc)
nasion_add_unit_test(calibrate SOURCES CalibrateTest.cpp LABEL hil TIMEOUT 300
  LIBS nasion::firmware_pipeline nasion::firmware_session nasion::sim_session)
# Not a test: the calibration's error over rigs and seeds (tests/README.md).
add_executable(calibration_figures CalibrationFigures.cpp)
target_link_libraries(calibration_figures PRIVATE nasion::firmware_session nasion::sim_session)
target_compile_options(calibration_figures PRIVATE ${NASION_WARNINGS})
