# hal/camera/k4a: live Azure Kinect capture. Compiled against the Azure Kinect SDK's public
# headers (NASION_K4A_INCLUDE_DIR: the installed SDK's, found on the usual prefixes, e.g.
# -DCMAKE_PREFIX_PATH=/opt/k4a; toolchain/ may add a copy to search with NASION_K4A_EXTRA_INCLUDE_DIRS).
# libk4a itself is not linked: the backend loads it at run time (src/K4aApi.hpp), so one binary
# runs with and without the SDK.
# The headers are the same on every architecture: a cross build may take them from outside its
# sysroot (CMAKE_FIND_ROOT_PATH_BOTH).
find_path(NASION_K4A_INCLUDE_DIR k4a/k4a.h PATHS ${NASION_K4A_EXTRA_INCLUDE_DIRS} CMAKE_FIND_ROOT_PATH_BOTH
  DOC "the Azure Kinect SDK's include directory (holding k4a/k4a.h)")
if(NASION_K4A_INCLUDE_DIR)
  nasion_add_library(hal_camera_k4a SOURCES src/K4aSource.cpp src/K4aApi.cpp
    PUBLIC_DEPS nasion::hal_camera PRIVATE_DEPS ${CMAKE_DL_LIBS})
  # SYSTEM: the SDK's headers are not ours to keep free of our warnings.
  target_include_directories(nasion_hal_camera_k4a SYSTEM PRIVATE ${NASION_K4A_INCLUDE_DIR})
  message(STATUS "Azure Kinect SDK headers: ${NASION_K4A_INCLUDE_DIR}: live camera backend built "
                 "(libk4a is loaded at run time)")
else()
  message(STATUS "Azure Kinect SDK headers not found (NASION_K4A_INCLUDE_DIR): live camera "
                 "backend not built (recordings only)")
endif()
