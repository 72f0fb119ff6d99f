# hil: synthetic sessions replayed through the real playback, pairing, decode and tracker.
nasion_add_unit_test(tracking SOURCES TrackingTest.cpp LABEL hil TIMEOUT 900
  LIBS nasion::firmware_pipeline nasion::sim_session nasion::hal_camera_recorded nasion_test_alloc)
nasion_add_unit_test(run SOURCES RunTest.cpp LABEL hil TIMEOUT 600
  LIBS nasion::sim_session nasion::tracking_eval nasion::hal_gpio_sim ARGS $<TARGET_FILE:nasion>)
if(TARGET test_run)
  target_compile_definitions(test_run PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
nasion_add_unit_test(appliance SOURCES ApplianceTest.cpp LABEL hil TIMEOUT 900
  LIBS nasion::firmware_pipeline nasion::sim_session nasion::hal_gpio_sim nasion_test_alloc)
nasion_add_unit_test(faults SOURCES FaultInjectionTest.cpp LABEL hil TIMEOUT 600
  LIBS nasion::firmware_pipeline nasion::sim_session nasion::hal_gpio_sim nasion::tracking_eval)
if(TARGET test_faults)
  # `nasion echo` as the DDS reader that stops acknowledging.
  target_compile_definitions(test_faults PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 NASION_CLI="$<TARGET_FILE:nasion>")
  add_dependencies(test_faults nasion)
endif()
if(TARGET k4a_double)
  nasion_add_unit_test(live SOURCES LiveTest.cpp LABEL hil TIMEOUT 300
    LIBS nasion::sim_session nasion::tracking_eval nasion::hal_camera_recorded nasion::hal_gpio_sim
    nlohmann_json::nlohmann_json
    ARGS $<TARGET_FILE:nasion> $<TARGET_FILE:k4a_double>)
  if(TARGET test_live)
    target_compile_definitions(test_live PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(test_live nasion k4a_double)
  endif()
endif()
# OpenIGTLink's own example client (Debian openigtlink-examples: its sources) against the
# appliance's OpenIGTLink server.
set(NASION_IGTL_EXAMPLES /usr/share/doc/openigtlink-examples/examples)
if(EXISTS ${NASION_IGTL_EXAMPLES}/Receiver/ReceiveClient.cxx AND NOT NASION_FUZZ)
  add_executable(igtl_receive_client ${NASION_IGTL_EXAMPLES}/Receiver/ReceiveClient.cxx)
  target_link_libraries(igtl_receive_client PRIVATE nasion_openigtlink)
  target_compile_options(igtl_receive_client PRIVATE -w)  # their code, their warnings
  nasion_add_unit_test(igtl SOURCES IgtlTest.cpp LABEL hil TIMEOUT 300
    LIBS nasion::sim_session ARGS $<TARGET_FILE:nasion> $<TARGET_FILE:igtl_receive_client>)
else()
  message(STATUS "openigtlink-examples is not installed: no hil.igtl")
endif()
nasion_add_unit_test(calibrate SOURCES CalibrateTest.cpp LABEL hil TIMEOUT 300
  LIBS nasion::firmware_pipeline nasion::firmware_session nasion::sim_session)
nasion_add_unit_test(rig_check SOURCES RigCheckTest.cpp LABEL hil TIMEOUT 300
  LIBS nasion::firmware_pipeline nasion::firmware_session nasion::sim_session)
# Not a test: the rig check's false alarms and detection delay over subjects and seeds.
add_executable(rig_check_figures RigCheckFigures.cpp)
target_link_libraries(rig_check_figures PRIVATE nasion::firmware_pipeline nasion::firmware_session
                                                nasion::sim_session)
target_compile_options(rig_check_figures PRIVATE ${NASION_WARNINGS})
# Not a test: the calibration's error over rigs and seeds (tests/README.md).
add_executable(calibration_figures CalibrationFigures.cpp)
target_link_libraries(calibration_figures PRIVATE nasion::firmware_session nasion::sim_session)
target_compile_options(calibration_figures PRIVATE ${NASION_WARNINGS})
# DDS Security with Debian's Cyclone plugins; the certificates are made at test time.
nasion_add_unit_test(dds_security SOURCES DdsSecurityTest.cpp LABEL hil TIMEOUT 120
  LIBS nasion::comms_dds)
if(TARGET test_dds_security)
  target_compile_definitions(test_dds_security PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
nasion_add_unit_test(enroll TARGET test_hil_enroll SOURCES EnrollTest.cpp LABEL hil TIMEOUT 300
  LIBS nasion::firmware_pipeline nasion::firmware_session nasion::sim_session nasion::tracking_enroll)
