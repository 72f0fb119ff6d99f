# tracking/core/testing: test support shared by tracking/'s unit tests (header-only): the
# numerical-Jacobian checker, random poses, and a synthetic face with its depth renders.
if(NASION_TESTS)
  nasion_add_library(tracking_testing INTERFACE PUBLIC_DEPS nasion::tracking_core GTest::gtest)
endif()
