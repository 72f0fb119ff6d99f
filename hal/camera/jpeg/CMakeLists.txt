# hal/camera/jpeg: MJPEG decode (full, DCT-scaled, region of interest) into pooled buffers.
find_package(JPEG REQUIRED)
nasion_add_library(hal_camera_jpeg SOURCES src/Jpeg.cpp PRIVATE_DEPS JPEG::JPEG)
nasion_add_unit_test(hal.jpeg SOURCES test/JpegTest.cpp LIBS nasion::hal_camera_jpeg nasion_test_alloc)
nasion_add_fuzz_target(jpeg_decode SOURCES test/JpegFuzz.cpp LIBS nasion::hal_camera_jpeg
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/jpeg)
