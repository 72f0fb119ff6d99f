# tracking/core: rigid transforms, the Azure Kinect camera model, device and rig calibration.
# Pure: no threads, no I/O beyond the explicit load/save helpers, no allocation in hot functions.
nasion_add_library(tracking_core
  SOURCES src/Lie.cpp src/Interpolation.cpp src/PoseHistory.cpp src/CameraModel.cpp
          src/Calibration.cpp src/Rig.cpp src/PoseCsv.cpp src/GaussNewton.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
add_subdirectory(testing)

nasion_add_unit_test(core.lie SOURCES test/LieTest.cpp test/InterpolationTest.cpp test/PoseHistoryTest.cpp
  test/PoseCsvTest.cpp
  LIBS nasion::tracking_core nasion::tracking_testing)
nasion_add_unit_test(core.camera_model SOURCES test/CameraModelTest.cpp
  LIBS nasion::tracking_core nasion::tracking_testing OpenCV::calib3d OpenCV::core)
nasion_add_unit_test(core.calibration SOURCES test/CalibrationTest.cpp test/RigTest.cpp
  LIBS nasion::tracking_core nasion::tracking_testing nlohmann_json::nlohmann_json)

nasion_add_fuzz_target(calibration_json SOURCES test/CalibrationFuzz.cpp LIBS nasion::tracking_core
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/calibration)
nasion_add_fuzz_target(rig_json SOURCES test/RigFuzz.cpp LIBS nasion::tracking_core
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/rig)
nasion_add_fuzz_target(pose_csv SOURCES test/PoseCsvFuzz.cpp LIBS nasion::tracking_core
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/posecsv)
