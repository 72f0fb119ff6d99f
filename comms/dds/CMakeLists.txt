# comms/dds: the box's topics (comms/idl) on Cyclone DDS, with their ROS 2 mirrors.
find_package(CycloneDDS 0.10 REQUIRED)
idlc_generate(TARGET nasion_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/../idl/Nasion.idl
                                      ${CMAKE_CURRENT_SOURCE_DIR}/../idl/Ros2.idl
              DEFAULT_EXTENSIBILITY final)
nasion_add_library(comms_dds
  SOURCES src/Messages.cpp src/Bus.cpp
  PUBLIC_DEPS nasion::tracking_core
  PRIVATE_DEPS nasion_idl CycloneDDS::ddsc)

nasion_add_unit_test(comms.messages SOURCES test/MessagesTest.cpp LIBS nasion::comms_dds)
nasion_add_unit_test(comms.publish_allocation SOURCES test/PublishAllocationTest.cpp
  LIBS nasion::comms_dds nasion_test_alloc)
