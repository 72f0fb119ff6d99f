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
