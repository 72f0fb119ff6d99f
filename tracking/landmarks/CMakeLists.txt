# tracking/landmarks: 68-point face landmarks with dlib. dlib's headers stay in one translation
# unit (src/DlibLandmarks.cpp); the rest of nasion sees Landmarks.hpp only.
# BlazeFace, the fast acquisition detector, runs on OpenCV DNN (headers in src/BlazeFace.cpp).
find_package(dlib REQUIRED)
# Debian's dlib targets name their dependencies by absolute path (/usr/lib/<triplet>/libpng.so);
# in a cross build those are the sysroot's.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSROOT)
  get_target_property(_dlib_libs dlib::dlib INTERFACE_LINK_LIBRARIES)
  list(TRANSFORM _dlib_libs REPLACE "^/usr/" "${CMAKE_SYSROOT}/usr/")
  set_target_properties(dlib::dlib PROPERTIES INTERFACE_LINK_LIBRARIES "${_dlib_libs}")
endif()
nasion_find_opencv(core imgproc dnn)
nasion_add_library(tracking_landmarks SOURCES src/DlibLandmarks.cpp src/Ert.cpp src/BlazeFace.cpp
  PUBLIC_DEPS nasion::tracking_core PRIVATE_DEPS dlib::dlib OpenCV::dnn OpenCV::imgproc OpenCV::core)
target_compile_definitions(nasion_tracking_landmarks PRIVATE
  NASION_LANDMARKS_MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
# dlib's headers do not build cleanly with our -Wconversion/-Wshadow set; they are system headers.
get_target_property(_dlib_inc dlib::dlib INTERFACE_INCLUDE_DIRECTORIES)
if(_dlib_inc)
  target_include_directories(nasion_tracking_landmarks SYSTEM PRIVATE ${_dlib_inc})
endif()
# The installed appliance's copy (firmware/pipeline InstallPaths). dlib's 68-point model is not
# copied: it is Debian's libdlib-data (/usr/share/dlib), a dependency of the package.
install(FILES models/face_detection_front_128x128_barracuda.onnx models/LICENSE.blazeface
        DESTINATION ${CMAKE_INSTALL_DATADIR}/nasion/models)
nasion_add_unit_test(landmarks SOURCES test/LandmarksTest.cpp LIBS nasion::tracking_landmarks nasion_test_alloc)
