# tracking/track: the tracker: landmark fits, the methods' dispatch, gates and motion (pure).
nasion_add_library(tracking_track
  SOURCES src/Tracker.cpp src/FaceRegions.cpp src/MotionModel.cpp src/Gates.cpp src/RigCheck.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::tracking_landmarks nasion::tracking_phm
              nasion::tracking_fusion nasion::tracking_filter
  PRIVATE_DEPS nasion::tracking_stereo)
nasion_add_unit_test(track SOURCES test/TrackTest.cpp
  LIBS nasion::tracking_track nasion::tracking_testing nasion_test_alloc
  TIMEOUT 900)  # 250 s under clang ASan+UBSan (the fuzz preset) beside another test
