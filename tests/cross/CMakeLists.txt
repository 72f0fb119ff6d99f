# cross: tests of a cross build (the cross-aarch64 preset) against the host's own build.
set(NASION_HOST_NASION "${PROJECT_SOURCE_DIR}/build/release/firmware/cli/nasion" CACHE FILEPATH
    "The x86-64 nasion that cross.poses compares the cross-built one with")
add_test(NAME cross.poses
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cross-poses.sh ${CMAKE_CURRENT_BINARY_DIR}/poses
                 ${NASION_HOST_NASION} $<TARGET_FILE:nasion> ${CMAKE_CROSSCOMPILING_EMULATOR})
set_tests_properties(cross.poses PROPERTIES LABELS cross TIMEOUT 1800 SKIP_RETURN_CODE 77)
