# firmware/pipeline: the appliance. Topology.hpp says what the box is (stages, queues, threads);
# each stage is a class with its test beside it; Appliance.cpp boots the parts and supervises.
nasion_add_library(firmware_pipeline
  SOURCES src/Stage.cpp src/CaptureStage.cpp src/PairingStage.cpp src/PoseStage.cpp
          src/PublishStage.cpp src/GpioStage.cpp src/UsbMonitorStage.cpp src/Watchdog.cpp src/RunStats.cpp
          src/Topology.cpp src/TriggerStage.cpp src/SyncOutput.cpp src/TrackStage.cpp
          src/StateMachine.cpp src/Threads.cpp src/Config.cpp src/Appliance.cpp src/IgtlStage.cpp
          src/PulseIoStage.cpp src/FailSafe.cpp src/LoopingSource.cpp src/InstallPaths.cpp
          src/RecordStage.cpp
  PUBLIC_DEPS nasion::firmware_session nasion::hal_gpio nasion::comms_dds nasion::comms_igtl nasion::hal_camera
              nasion::hal_camera_jpeg nasion::hal_camera_mkv
              nasion::hal_clock nasion::hal_usb nasion::tracking_track nasion::tracking_eval nasion::board
  PRIVATE_DEPS nasion::hal_camera_sources nasion::hal_gpio_backends yaml-cpp)
# A build tree's data (the boards' DDS profiles, the BlazeFace model) is found in the source tree;
# an installed executable's in its prefix (src/InstallPaths.cpp).
target_compile_definitions(nasion_firmware_pipeline PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  NASION_VERSION="${PROJECT_VERSION}")
nasion_add_unit_test(firmware.trigger_stage SOURCES test/TriggerStageTest.cpp
  LIBS nasion::firmware_pipeline nasion::hal_gpio_sim nasion_test_alloc)
nasion_add_unit_test(firmware.sync_output SOURCES test/SyncOutputTest.cpp LIBS nasion::firmware_pipeline)
nasion_add_unit_test(firmware.state_machine SOURCES test/StateMachineTest.cpp LIBS nasion::firmware_pipeline)
nasion_add_unit_test(firmware.stages
  SOURCES test/CaptureStageTest.cpp test/PairingStageTest.cpp test/PublishStageTest.cpp
          test/GpioStageTest.cpp test/PoseStageTest.cpp test/UsbMonitorStageTest.cpp
          test/WatchdogTest.cpp test/RunStatsTest.cpp test/ThreadsTest.cpp test/FailSafeTest.cpp
          test/IgtlStageTest.cpp test/LoopingSourceTest.cpp test/CommandTest.cpp test/InstallPathsTest.cpp
  LIBS nasion::firmware_pipeline nasion::hal_camera_sources nasion::hal_gpio_sim nasion_test_alloc)
if(TARGET test_firmware.stages)
  target_compile_definitions(test_firmware.stages PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
nasion_add_unit_test(firmware.config SOURCES test/ConfigTest.cpp LIBS nasion::firmware_pipeline nasion::board)
if(TARGET test_firmware.config)
  target_compile_definitions(test_firmware.config PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
nasion_add_fuzz_target(config SOURCES test/ConfigFuzz.cpp LIBS nasion::firmware_pipeline
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/config)
