# hal/camera/recorded: playback of Azure Kinect recordings through the CaptureSource interface.
nasion_add_library(hal_camera_recorded
  SOURCES src/RecordedSource.cpp
  PUBLIC_DEPS nasion::hal_camera nasion::hal_camera_mkv)

nasion_add_unit_test(hal.recording SOURCES test/RecordingTest.cpp
  LIBS nasion::hal_camera_recorded nasion::hal_camera_jpeg nlohmann_json::nlohmann_json)
nasion_add_unit_test(hal.playback_allocation SOURCES test/PlaybackAllocationTest.cpp
  LIBS nasion::hal_camera_recorded nasion::hal_camera_jpeg nasion_test_alloc)
nasion_add_fuzz_target(recording SOURCES test/RecordingFuzz.cpp LIBS nasion::hal_camera_recorded
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/mkv)
