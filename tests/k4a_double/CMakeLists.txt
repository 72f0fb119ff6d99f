# libk4a_double.so: a test double of libk4a over recorded sessions (README.md), and the live
# backend's unit tests against it. Built where the backend is (the SDK's headers were found).
if(NOT TARGET nasion_hal_camera_k4a OR NOT NASION_TESTS)
  return()
endif()
add_library(k4a_double SHARED K4aDouble.cpp)
target_include_directories(k4a_double SYSTEM PRIVATE ${NASION_K4A_INCLUDE_DIR})
target_link_libraries(k4a_double PRIVATE nasion::hal_camera_recorded)
target_compile_options(k4a_double PRIVATE ${NASION_WARNINGS})
# Only the k4a_ functions are the library's; every other symbol it needs is resolved at link
# (except under clang's sanitizers, whose runtime is linked into the executable only).
target_link_options(k4a_double PRIVATE -Wl,--exclude-libs,ALL $<$<NOT:$<BOOL:${NASION_FUZZ}>>:-Wl,-z,defs>)
# The static libraries it links go into a shared object.
set_property(TARGET nasion_hal_camera_recorded nasion_hal_camera_mkv nasion_hal_camera
             nasion_tracking_core PROPERTY POSITION_INDEPENDENT_CODE ON)

nasion_add_unit_test(hal.k4a_double SOURCES K4aSourceTest.cpp
  LIBS nasion::hal_camera_k4a nasion::hal_camera_sources nasion::hal_camera_mkv)
if(TARGET test_hal.k4a_double)
  add_dependencies(test_hal.k4a_double k4a_double)
  target_compile_definitions(test_hal.k4a_double PRIVATE NASION_K4A_DOUBLE="$<TARGET_FILE:k4a_double>")
endif()
nasion_add_unit_test(hal.k4a_double_faults SOURCES K4aFaultTest.cpp
  LIBS nasion::hal_camera_k4a nasion::hal_camera_mkv)
if(TARGET test_hal.k4a_double_faults)
  add_dependencies(test_hal.k4a_double_faults k4a_double)
  target_compile_definitions(test_hal.k4a_double_faults PRIVATE
    NASION_K4A_DOUBLE="$<TARGET_FILE:k4a_double>")
endif()
