# Project-wide CMake helpers. Every unit uses these, so warnings, sanitizers and test naming are the
# same everywhere.

set(NASION_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                    $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual>)
if(NASION_WERROR)
  list(APPEND NASION_WARNINGS -Werror)
endif()

# The hardening flags Debian's dpkg-buildflags gives a package (lintian checks them): the
# release and cross-aarch64 presets, i.e. what is shipped.
option(NASION_HARDEN "Build with Debian's hardening flags (stack protector, fortify, RELRO, BIND_NOW)" OFF)
if(NASION_HARDEN)
  add_compile_options(-fstack-protector-strong -D_FORTIFY_SOURCE=2 -Wformat -Werror=format-security)
  add_link_options(-Wl,-z,relro -Wl,-z,now)
endif()

if(NASION_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# nasion_add_library(<name> [STATIC|INTERFACE] SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# Creates nasion_<name> with alias nasion::<name>; the unit's public headers are in include/.
function(nasion_add_library name)
  cmake_parse_arguments(A "INTERFACE" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target nasion_${name})
  if(A_INTERFACE)
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(${target} INTERFACE ${A_PUBLIC_DEPS})
  else()
    add_library(${target} STATIC ${A_SOURCES})
    target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
    target_link_libraries(${target} PUBLIC ${A_PUBLIC_DEPS} PRIVATE ${A_PRIVATE_DEPS})
    target_compile_options(${target} PRIVATE ${NASION_WARNINGS})
  endif()
  add_library(nasion::${name} ALIAS ${target})
endfunction()

set(NASION_TEST_TIMEOUT_SCALE 1 CACHE STRING "Factor on every test's timeout (10 under qemu-user)")
if(CMAKE_CROSSCOMPILING_EMULATOR AND NASION_TEST_TIMEOUT_SCALE EQUAL 1)
  set(NASION_TEST_TIMEOUT_SCALE 10)
endif()

# nasion_add_unit_test(<name> SOURCES ... LIBS ... [LABEL unit|hil|integration] [ARGS ...]
#                      [WRAPPER program] [TARGET test_x])
# Builds a GoogleTest executable test_<name> (or TARGET) and registers it as ctest '<label>.<name>' (run
# through WRAPPER when given, e.g. umockdev-wrapper).
function(nasion_add_unit_test name)
  if(NOT NASION_TESTS)
    return()
  endif()
  cmake_parse_arguments(A "" "LABEL;TIMEOUT;WRAPPER;TARGET" "SOURCES;LIBS;ARGS" ${ARGN})
  if(NOT A_LABEL)
    set(A_LABEL unit)
  endif()
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  # Under an emulator (qemu-user in the cross-aarch64 preset) tests run several times slower.
  math(EXPR A_TIMEOUT "${A_TIMEOUT} * ${NASION_TEST_TIMEOUT_SCALE}")
  set(target test_${name})
  if(A_TARGET)  # two labels' tests of one name (unit.enroll, hil.enroll)
    set(target ${A_TARGET})
  endif()
  add_executable(${target} ${A_SOURCES})
  target_link_libraries(${target} PRIVATE ${A_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_options(${target} PRIVATE ${NASION_WARNINGS})
  target_compile_definitions(${target} PRIVATE NASION_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
                                               NASION_ASSETS_DIR="${NASION_ASSETS_DIR}")
  add_test(NAME ${A_LABEL}.${name} COMMAND ${A_WRAPPER} $<TARGET_FILE:${target}> ${A_ARGS})
  set_tests_properties(${A_LABEL}.${name} PROPERTIES LABELS ${A_LABEL} TIMEOUT ${A_TIMEOUT})
  # The label's build target (nasion_<label>_tests): the test and every target its arguments
  # name with $<TARGET_FILE:...>, so that a preset that runs one label builds only what it needs.
  set(needs ${target})
  foreach(arg ${A_ARGS})
    if(arg MATCHES "^\\$<TARGET_FILE:([^>]+)>$")
      list(APPEND needs ${CMAKE_MATCH_1})
    endif()
  endforeach()
  set_property(GLOBAL APPEND PROPERTY NASION_TESTS_${A_LABEL} ${needs})
  set_property(GLOBAL APPEND PROPERTY NASION_TEST_LABELS ${A_LABEL})
endfunction()

# After every unit: nasion_unit_tests, nasion_hil_tests, ... (see nasion_add_unit_test) and
# nasion_fuzz_targets, the targets `toolchain/run.sh test` builds for the fuzz (clang ASan+UBSan)
# preset.
function(nasion_add_label_targets)
  get_property(labels GLOBAL PROPERTY NASION_TEST_LABELS)
  if(labels)
    list(REMOVE_DUPLICATES labels)
  endif()
  foreach(label ${labels})
    get_property(targets GLOBAL PROPERTY NASION_TESTS_${label})
    list(REMOVE_DUPLICATES targets)
    add_custom_target(nasion_${label}_tests)
    add_dependencies(nasion_${label}_tests ${targets})
  endforeach()
  get_property(fuzz GLOBAL PROPERTY NASION_FUZZ_TARGETS)
  add_custom_target(nasion_fuzz_targets)
  if(fuzz)
    add_dependencies(nasion_fuzz_targets ${fuzz})
  endif()
endfunction()

# nasion_add_fuzz_target(<name> SOURCES ... LIBS ... CORPUS <dir>)
# With NASION_FUZZ (clang): a libFuzzer binary fuzz_<name>; ctest 'fuzz.<name>' runs a short,
# bounded fuzzing smoke from the seed corpus. Without it: the same entry point linked to a replay
# driver; ctest 'fuzz.<name>' runs every seed through it (catches regressions under gcc/ASan).
set(NASION_FUZZ_SMOKE_SECONDS 10 CACHE STRING "Seconds of fuzzing per target in the smoke test")
function(nasion_add_fuzz_target name)
  if(NOT NASION_TESTS)
    return()
  endif()
  cmake_parse_arguments(A "" "CORPUS" "SOURCES;LIBS" ${ARGN})
  set(target fuzz_${name})
  add_executable(${target} ${A_SOURCES})
  set_property(GLOBAL APPEND PROPERTY NASION_FUZZ_TARGETS ${target})
  target_link_libraries(${target} PRIVATE ${A_LIBS})
  target_compile_options(${target} PRIVATE ${NASION_WARNINGS})
  if(NASION_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    set(work ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
    add_test(NAME fuzz.${name}
             COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                     $<TARGET_FILE:${target}> -max_total_time=${NASION_FUZZ_SMOKE_SECONDS}
                     -timeout=5 -rss_limit_mb=2048 -print_final_stats=1
                     -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/crash_${name}_ ${work} ${A_CORPUS})
    file(MAKE_DIRECTORY ${work})
  else()
    target_link_libraries(${target} PRIVATE nasion_fuzz_replay)
    add_test(NAME fuzz.${name} COMMAND ${target} ${A_CORPUS})
  endif()
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 600)
endfunction()

# OpenCV: Debian splits it into per-module -dev packages, and only libopencv-dev (which pulls in
# every module, VTK included) ships OpenCVConfig.cmake. We depend on single modules, so import
# them directly: nasion_find_opencv(core calib3d ...) defines OpenCV::<module>.
function(nasion_find_opencv)
  find_path(NASION_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  foreach(module ${ARGN})
    if(NOT TARGET OpenCV::${module})
      find_library(NASION_OPENCV_${module} opencv_${module} REQUIRED)
      add_library(OpenCV::${module} SHARED IMPORTED GLOBAL)
      set_target_properties(OpenCV::${module} PROPERTIES
        IMPORTED_LOCATION ${NASION_OPENCV_${module}}
        INTERFACE_INCLUDE_DIRECTORIES ${NASION_OPENCV_INCLUDE})
    endif()
  endforeach()
endfunction()

# The Azure Kinect SDK's public headers, for hal/camera/k4a where the SDK is not installed (it is
# not in Debian). An optional extra of the development machines: the workspace keeps the SDK's
# headers (MIT) in ../shared/third-party/azure-kinect-sdk beside the checkout. They are searched
# after the system's, so a box with the SDK installed uses its own. Nothing is copied.
set(NASION_K4A_EXTRA_INCLUDE_DIRS "")
get_filename_component(_nasion_k4a_shared
  "${CMAKE_SOURCE_DIR}/../shared/third-party/azure-kinect-sdk/include" ABSOLUTE)
if(EXISTS "${_nasion_k4a_shared}/k4a/k4a.h")
  list(APPEND NASION_K4A_EXTRA_INCLUDE_DIRS "${_nasion_k4a_shared}")
endif()
