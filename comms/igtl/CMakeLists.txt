# comms/igtl: the box as an OpenIGTLink server (Debian libopenigtlink-dev, protocol 2) for 3D
# Slicer and PLUS. The only code that includes OpenIGTLink headers.
find_package(OpenIGTLink REQUIRED NO_MODULE)
add_library(nasion_openigtlink INTERFACE)
# SYSTEM: the library's headers do not pass the project's warnings.
target_include_directories(nasion_openigtlink SYSTEM INTERFACE ${OpenIGTLink_INCLUDE_DIRS})
target_link_directories(nasion_openigtlink INTERFACE ${OpenIGTLink_LIBRARY_DIRS})
target_link_libraries(nasion_openigtlink INTERFACE ${OpenIGTLink_LIBRARIES})

nasion_add_library(comms_igtl
  SOURCES src/IgtlWire.cpp src/IgtlServer.cpp
  PUBLIC_DEPS nasion::tracking_core
  PRIVATE_DEPS nasion_openigtlink)

# Our own client (test/IgtlTestClient.hpp) reads what the server sends with libopenigtlink's
# message classes, so the encoder is checked against the library's decoder.
nasion_add_unit_test(comms.igtl SOURCES test/IgtlServerTest.cpp
  LIBS nasion::comms_igtl nasion_openigtlink nasion_test_alloc)
nasion_add_fuzz_target(igtl_receive SOURCES test/IgtlReceiveFuzz.cpp LIBS nasion::comms_igtl
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/igtl)
