# tracking/filter: the optional constant-velocity Kalman filter on SE(3) (pure, fixed size).
nasion_add_library(tracking_filter SOURCES src/Filter.cpp PUBLIC_DEPS nasion::tracking_core)
nasion_add_unit_test(filter SOURCES test/FilterTest.cpp LIBS nasion::tracking_filter)
