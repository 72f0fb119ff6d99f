# tracking/stereo: the landmark geometry of the study's stereo and monocular methods (pure).
nasion_add_library(tracking_stereo SOURCES src/Triangulation.cpp src/RigidAlignment.cpp src/Pnp.cpp
  PUBLIC_DEPS nasion::tracking_core)
nasion_add_unit_test(stereo SOURCES test/StereoTest.cpp
  LIBS nasion::tracking_stereo nasion::tracking_testing)
