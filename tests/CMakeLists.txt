# Cross-layer tests: hil/ (recorded streams), integration/ (processes over DDS), fuzz/, bench/.
# Unit tests live beside the code they test.
add_subdirectory(bench)
add_subdirectory(k4a_double)
if(NOT NASION_TESTS)
  return()
endif()
# Replaces global operator new/delete (on top of malloc, so ASan still sees every block) in the
# test executables that link it.
add_library(nasion_test_alloc STATIC support/AllocationCounter.cpp)
target_include_directories(nasion_test_alloc PUBLIC support)
target_compile_options(nasion_test_alloc PRIVATE ${NASION_WARNINGS})
if(NOT NASION_FUZZ)
  add_library(nasion_fuzz_replay STATIC fuzz/Replay.cpp)
  target_compile_options(nasion_fuzz_replay PRIVATE ${NASION_WARNINGS})
endif()

# The layering rules of docs/architecture.md, section 2, checked over the source tree, and the
# checker checked against a tree that breaks them.
add_test(NAME unit.layering COMMAND ${PROJECT_SOURCE_DIR}/toolchain/check-layers.sh ${PROJECT_SOURCE_DIR})
add_test(NAME unit.layering_detects_violations
         COMMAND ${PROJECT_SOURCE_DIR}/toolchain/test-check-layers.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(unit.layering unit.layering_detects_violations PROPERTIES LABELS unit)

# integration: processes over real Cyclone DDS on loopback.
if(NOT NASION_FUZZ)
  add_executable(test_publisher integration/TestPublisher.cpp)
  target_link_libraries(test_publisher PRIVATE nasion::comms_dds)
  target_compile_options(test_publisher PRIVATE ${NASION_WARNINGS})
  nasion_add_unit_test(dds LABEL integration TIMEOUT 200 SOURCES integration/DdsTest.cpp
    LIBS nlohmann_json::nlohmann_json
    ARGS $<TARGET_FILE:nasion> $<TARGET_FILE:test_publisher>
         ${PROJECT_SOURCE_DIR}/board/loopback/cyclonedds.xml)
  # The integrator's minimal C subscriber (comms/README.md, "Integrating"): its own types from the
  # IDL through idlc, 30 HeadPoses from the test publisher, each line checked.
  find_package(CycloneDDS 0.10 REQUIRED)
  idlc_generate(TARGET nasion_idl_c FILES ${PROJECT_SOURCE_DIR}/comms/idl/Nasion.idl
                DEFAULT_EXTENSIBILITY final)
  add_executable(minimal_subscriber integration/MinimalSubscriber.c)
  target_link_libraries(minimal_subscriber PRIVATE nasion_idl_c CycloneDDS::ddsc)
  add_test(NAME integration.minimal_subscriber
           COMMAND ${PROJECT_SOURCE_DIR}/tests/integration/minimal-subscriber.sh
                   $<TARGET_FILE:minimal_subscriber> $<TARGET_FILE:test_publisher>
                   ${PROJECT_SOURCE_DIR}/board/loopback/cyclonedds.xml)
  set_tests_properties(integration.minimal_subscriber PROPERTIES LABELS integration TIMEOUT 60)
  # And the ROS 2 consumer of the standard mirror, from the ROS 2 IDL alone (ROS is not installed).
  idlc_generate(TARGET nasion_ros2_idl_c FILES ${PROJECT_SOURCE_DIR}/comms/idl/Ros2.idl
                DEFAULT_EXTENSIBILITY final)
  add_executable(minimal_ros_subscriber integration/MinimalRosSubscriber.c)
  target_link_libraries(minimal_ros_subscriber PRIVATE nasion_ros2_idl_c CycloneDDS::ddsc)
  add_test(NAME integration.minimal_ros_subscriber
           COMMAND ${PROJECT_SOURCE_DIR}/tests/integration/minimal-ros-subscriber.sh
                   $<TARGET_FILE:minimal_ros_subscriber> $<TARGET_FILE:test_publisher>
                   ${PROJECT_SOURCE_DIR}/board/loopback/cyclonedds.xml)
  set_tests_properties(integration.minimal_ros_subscriber PROPERTIES LABELS integration TIMEOUT 60)
endif()

# cross: a cross-built nasion against the host's (toolchain/run.sh cross).
if(CMAKE_CROSSCOMPILING AND NOT NASION_FUZZ)
  add_subdirectory(cross)
endif()

# hil: recorded (synthetic) sessions through the real pipeline.
if(NOT NASION_FUZZ)
  add_subdirectory(hil)
endif()
