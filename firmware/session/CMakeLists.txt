# firmware/session: a recorded session directory opened once for every user (nasion track, the
# appliance's replay, the benchmarks, the hil tests).
nasion_add_library(firmware_session SOURCES src/Session.cpp src/Calibrate.cpp src/Enroll.cpp
  PUBLIC_DEPS nasion::hal_camera_recorded nasion::tracking_core nasion::tracking_phm nasion::tracking_eval
              nasion::tracking_calib nasion::tracking_enroll
  PRIVATE_DEPS nasion::hal_camera_jpeg nasion::tracking_landmarks nasion::tracking_stereo
    nlohmann_json::nlohmann_json)
nasion_add_unit_test(firmware.session SOURCES test/SessionTest.cpp LIBS nasion::firmware_session)
