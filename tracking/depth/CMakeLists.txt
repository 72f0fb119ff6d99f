# tracking/depth: the projective point-to-plane term and ICP of the PHM face (pure).
nasion_add_library(tracking_depth SOURCES src/PointToPlane.cpp src/Icp.cpp src/DepthAgreement.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::tracking_phm)
nasion_add_unit_test(depth SOURCES test/DepthTest.cpp
  LIBS nasion::tracking_depth nasion::tracking_testing)
