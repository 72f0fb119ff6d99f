# tracking/calib: rig calibration (pure): calibration boards, their detection (OpenCV calib3d and
# aruco, Debian's libopencv-contrib-dev), the extrinsic solve of the Kinect rig and the stereo
# calibration of ordinary camera pairs.
nasion_find_opencv(core imgproc calib3d aruco)
nasion_add_library(tracking_calib SOURCES src/Board.cpp src/Detect.cpp src/RigCalib.cpp
  src/StereoPair.cpp src/DepthScale.cpp
  PUBLIC_DEPS nasion::tracking_core
  PRIVATE_DEPS OpenCV::aruco OpenCV::calib3d OpenCV::imgproc OpenCV::core)
nasion_add_unit_test(calib SOURCES test/CalibTest.cpp
  LIBS nasion::tracking_calib nasion::tracking_testing OpenCV::imgproc OpenCV::core)
