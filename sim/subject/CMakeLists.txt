# sim/subject: synthetic subjects (the head scan annotated with dlib's landmarks, a face photograph
# warped onto it, per-subject variation, the PHM and its named points).
nasion_add_library(sim_subject
  SOURCES src/Mesh.cpp src/Annotate.cpp src/Subject.cpp src/NamedPoints.cpp src/MakeSubject.cpp
  PUBLIC_DEPS nasion::sim_raster nasion::tracking_landmarks nasion::tracking_phm
  PRIVATE_DEPS nasion::tracking_enroll)
target_compile_definitions(nasion_sim_subject PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                      NASION_ASSETS_DIR="${NASION_ASSETS_DIR}")
