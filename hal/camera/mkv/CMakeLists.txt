# hal/camera/mkv: the Azure Kinect recording format. Writer on libmatroska/libebml (the SDK's own
# library); reader is a bounded, allocation-free EBML parser of ours (see MkvReader.hpp for why).
pkg_check_modules(MATROSKA REQUIRED IMPORTED_TARGET libmatroska libebml)

nasion_add_library(hal_camera_mkv
  SOURCES src/K4aFormat.cpp src/MkvWriter.cpp src/MkvReader.cpp
  PUBLIC_DEPS nasion::hal_camera
  PRIVATE_DEPS PkgConfig::MATROSKA)
