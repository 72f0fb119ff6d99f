# hal/camera/k4a: live Azure Kinect capture. The Azure Kinect Sensor SDK is not in Debian; this
# unit is built only when its header and library are found (e.g. -DCMAKE_PREFIX_PATH=/opt/k4a).
find_path(K4A_INCLUDE_DIR k4a/k4a.h)
find_library(K4A_LIBRARY k4a)
if(K4A_INCLUDE_DIR AND K4A_LIBRARY)
  nasion_add_library(hal_camera_k4a SOURCES src/K4aSource.cpp PUBLIC_DEPS nasion::hal_camera
    PRIVATE_DEPS ${K4A_LIBRARY})
  target_include_directories(nasion_hal_camera_k4a PRIVATE ${K4A_INCLUDE_DIR})
  message(STATUS "Azure Kinect SDK found: live camera backend enabled")
else()
  message(STATUS "Azure Kinect SDK not found: live camera backend not built (recordings only)")
endif()
