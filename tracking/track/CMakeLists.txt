# tracking/track: the study's methods and the fused stereo+depth+PHM tracker (pure).
nasion_add_library(tracking_track SOURCES src/Geometry.cpp src/Tracker.cpp src/Filter.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::tracking_landmarks nasion::tracking_phm)
nasion_add_unit_test(track SOURCES test/TrackTest.cpp LIBS nasion::tracking_track)
