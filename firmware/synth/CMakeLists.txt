# firmware/synth: synthetic subjects for `nasion synth` (wires the renderer, dlib and the PHM).
nasion_add_library(firmware_synth SOURCES src/Subjects.cpp
  PUBLIC_DEPS nasion::sim_session nasion::tracking_landmarks nasion::tracking_phm)
target_compile_definitions(nasion_firmware_synth PRIVATE NASION_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                         NASION_ASSETS_DIR="${NASION_ASSETS_DIR}")
nasion_add_unit_test(synth SOURCES test/SynthTest.cpp LABEL hil TIMEOUT 900
  LIBS nasion::firmware_synth nasion::hal_camera_recorded)
