# tracking/phm: the personalized head model file format.
nasion_add_library(tracking_phm SOURCES src/Phm.cpp src/Gltf.cpp src/Perturb.cpp PUBLIC_DEPS nasion::tracking_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
nasion_add_unit_test(phm SOURCES test/PhmTest.cpp test/GltfTest.cpp test/PerturbTest.cpp LIBS nasion::tracking_phm)
nasion_add_fuzz_target(phm SOURCES test/PhmFuzz.cpp LIBS nasion::tracking_phm
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/phm)
nasion_add_fuzz_target(glb SOURCES test/GltfFuzz.cpp LIBS nasion::tracking_phm
  CORPUS ${PROJECT_SOURCE_DIR}/tests/data/glb)
