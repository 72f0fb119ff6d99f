cmake_minimum_required(VERSION 3.25)
project(nasion VERSION 0.1.0 LANGUAGES C CXX)

# nasion: markerless head tracking appliance. Layers (see ARCHITECTURE.md, section 2):
#   tracking/  pure algorithms          hal/   devices and recordings
#   sim/       the synthetic world       comms/ DDS
#   board/     facts about a box         firmware/ the service and the CLI
#   tests/     cross-layer tests
# Each unit is one CMake library; the link graph and toolchain/check-layers.sh enforce the
# direction of dependencies.

option(NASION_WERROR "Treat warnings as errors" OFF)
option(NASION_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(NASION_SANITIZE "Build with ASan+UBSan" OFF)
option(NASION_TESTS "Build the tests (needs toolchain/packages-test.txt)" ON)
# Data the product uses at run time (the head scan for synthetic subjects), in the repository with
# its licence (assets/README.md).
set(NASION_ASSETS_DIR "${CMAKE_CURRENT_SOURCE_DIR}/assets" CACHE PATH "The repository's assets/ folder")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/toolchain/cmake")
include(GNUInstallDirs)
include(Nasion)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(yaml-cpp 0.7 REQUIRED)  # the appliance configuration (firmware/pipeline)

enable_testing()
if(NASION_TESTS)
  find_package(GTest REQUIRED)
  nasion_find_opencv(core calib3d)  # test reference for the camera model
endif()

add_subdirectory(tracking)
add_subdirectory(hal)
add_subdirectory(sim)
add_subdirectory(comms)
add_subdirectory(board)
add_subdirectory(firmware)
add_subdirectory(tests)

# The per-label build targets (nasion_unit_tests, ...; nasion_fuzz_targets): toolchain/run.sh test
# builds only these for the fuzz preset (clang ASan+UBSan: the unit tests and the fuzz targets).
nasion_add_label_targets()

# `cmake --install` and the Debian package (`toolchain/run.sh deb`, docs/deploy.md).
include(NasionPackage)
