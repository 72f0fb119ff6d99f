# tracking/enroll: head models from measurements (pure): surfaces to measure on, the 10-20
# positions, the registration of a model to a head, the TMS targets.
nasion_add_library(tracking_enroll
  SOURCES src/Surface.cpp src/TenTwenty.cpp src/HeadRegistration.cpp src/TmsTargets.cpp
    src/MakeHuman.cpp src/FaceFit.cpp src/TemplateMerge.cpp src/Enroll.cpp
    src/ModelError.cpp
  PUBLIC_DEPS nasion::tracking_core nasion::tracking_phm nasion::tracking_eval)
nasion_add_unit_test(enroll SOURCES test/TenTwentyTest.cpp test/HeadRegistrationTest.cpp
  test/MakeHumanTest.cpp test/FaceFitTest.cpp test/TemplateMergeTest.cpp test/EnrollTest.cpp
  LIBS nasion::tracking_enroll TIMEOUT 900)  # minutes under clang ASan+UBSan (the fuzz preset)
