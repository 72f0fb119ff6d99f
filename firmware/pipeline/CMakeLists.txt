# firmware/pipeline: the appliance's stages, wiring hal, tracking and comms.
nasion_add_library(firmware_pipeline SOURCES src/TriggerStage.cpp src/SyncOutput.cpp src/TrackStage.cpp
  src/StateMachine.cpp src/Threads.cpp src/Config.cpp src/Appliance.cpp
  PUBLIC_DEPS nasion::firmware_session nasion::hal_gpio nasion::comms_dds nasion::hal_camera nasion::hal_camera_jpeg nasion::tracking_track
  PRIVATE_DEPS nasion::hal_camera_recorded nasion::hal_clock nasion::tracking_eval nasion::board yaml-cpp)
# The boards' DDS profiles (board/<name>/cyclonedds.xml) are found here by default.
target_compile_definitions(nasion_firmware_pipeline PRIVATE NASION_BOARD_DIR="${PROJECT_SOURCE_DIR}/board")
nasion_add_unit_test(firmware.trigger_stage SOURCES test/TriggerStageTest.cpp
  LIBS nasion::firmware_pipeline nasion_test_alloc)
nasion_add_unit_test(firmware.sync_output SOURCES test/SyncOutputTest.cpp LIBS nasion::firmware_pipeline)
nasion_add_unit_test(firmware.state_machine SOURCES test/StateMachineTest.cpp LIBS nasion::firmware_pipeline)
nasion_add_unit_test(firmware.config SOURCES test/ConfigTest.cpp LIBS nasion::firmware_pipeline nasion::board)
if(TARGET test_firmware.config)
  target_compile_definitions(test_firmware.config PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
nasion_add_fuzz_target(config SOURCES test/ConfigFuzz.cpp LIBS nasion::firmware_pipeline
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/config)
