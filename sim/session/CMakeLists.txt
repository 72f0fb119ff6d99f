# sim/session: one device's render of the scene through the sensor model, and the session writer
# (Azure Kinect recordings, truth.csv, rig.json, session.json, reference.csv, subject.phm).
nasion_add_library(sim_session
  SOURCES src/Options.cpp src/Device.cpp src/Reference.cpp src/Session.cpp src/CalibrationSession.cpp
  PUBLIC_DEPS nasion::sim_raster nasion::sim_scene nasion::sim_sensor nasion::sim_subject
              nasion::hal_camera nasion::hal_camera_mkv nasion::hal_camera_jpeg
              nasion::tracking_calib)
nasion_add_unit_test(sim.session SOURCES test/SessionTest.cpp test/CalibrationSessionTest.cpp
  LIBS nasion::sim_session)
nasion_add_unit_test(synth SOURCES test/SynthTest.cpp LABEL hil TIMEOUT 900
  LIBS nasion::sim_session nasion::hal_camera_recorded)
