# sim/scene: what is where: the rig (two devices' factory calibrations, embedded from data/), the
# head motion presets and the neutral pose, the wall and the occluders.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/kinect-master.json MASTER_JSON)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/kinect-subordinate.json SUBORDINATE_JSON)
configure_file(src/EmbeddedCalibration.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/EmbeddedCalibration.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  data/kinect-master.json data/kinect-subordinate.json)

nasion_add_library(sim_scene
  SOURCES src/Motion.cpp src/Rig.cpp src/Scene.cpp ${CMAKE_CURRENT_BINARY_DIR}/EmbeddedCalibration.cpp
  PUBLIC_DEPS nasion::sim_raster nasion::tracking_core)
nasion_add_unit_test(sim.scene SOURCES test/SceneTest.cpp LIBS nasion::sim_scene)
