# comms/dds: the box's topics (comms/idl) on Cyclone DDS, with their ROS 2 mirrors.
find_package(CycloneDDS 0.10 REQUIRED)
idlc_generate(TARGET nasion_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/../idl/Nasion.idl
                                      ${CMAKE_CURRENT_SOURCE_DIR}/../idl/Ros2.idl
              DEFAULT_EXTENSIBILITY final)
nasion_add_library(comms_dds
  SOURCES src/Messages.cpp src/Bus.cpp
  PUBLIC_DEPS nasion::tracking_core
  PRIVATE_DEPS nasion_idl CycloneDDS::ddsc)

# DDS Security's builtin plugins: Debian's libddsc0debian puts them in a directory of their own;
# a Cyclone built from source next to libddsc.
get_target_property(_nasion_ddsc CycloneDDS::ddsc LOCATION)
get_filename_component(_nasion_ddsc_dir "${_nasion_ddsc}" DIRECTORY)
find_library(NASION_DDS_SECURITY_AUTH NAMES dds_security_auth
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian ${_nasion_ddsc_dir}
  NO_DEFAULT_PATH)
if(NASION_DDS_SECURITY_AUTH)
  get_filename_component(_nasion_sec_dir "${NASION_DDS_SECURITY_AUTH}" DIRECTORY)
  set_property(SOURCE src/Bus.cpp APPEND PROPERTY COMPILE_DEFINITIONS
    NASION_DDS_SECURITY_PLUGIN_DIR="${_nasion_sec_dir}")
  message(STATUS "DDS Security plugins: ${_nasion_sec_dir}")
else()
  message(STATUS "DDS Security plugins not found: dds.security needs dds.security.plugin_dir")
endif()

nasion_add_unit_test(comms.messages SOURCES test/MessagesTest.cpp LIBS nasion::comms_dds)
nasion_add_unit_test(comms.publish_allocation SOURCES test/PublishAllocationTest.cpp
  LIBS nasion::comms_dds nasion_test_alloc)
