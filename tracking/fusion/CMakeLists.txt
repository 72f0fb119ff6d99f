# tracking/fusion: the fused Gauss-Newton over landmark, depth and prior residual blocks (pure).
nasion_add_library(tracking_fusion SOURCES src/LandmarkTerm.cpp src/FusedSolver.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::tracking_depth
  PRIVATE_DEPS nasion::tracking_stereo)
nasion_add_unit_test(fusion SOURCES test/FusionTest.cpp
  LIBS nasion::tracking_fusion nasion::tracking_stereo nasion::tracking_testing)
