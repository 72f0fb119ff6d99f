# board/: facts about a box (GPIO line names, thread/CPU table, DDS profile, systemd and udev
# files). Data and constexpr tables only; see board/README.md.
add_library(nasion_board STATIC src/Boards.cpp)
target_include_directories(nasion_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(nasion_board PRIVATE ${NASION_WARNINGS})
add_library(nasion::board ALIAS nasion_board)
nasion_add_unit_test(board SOURCES test/BoardTest.cpp LIBS nasion::board)

# Installed: every board's example configuration and DDS profile (share/nasion/board/<name>/), the
# systemd unit and the udev rules where systemd and udev look for a package's files, and one
# board's pair as the box's /etc/nasion/ (the Debian package's conffiles; toolchain/cmake/
# NasionPackage.cmake). The boards' folders are the ones Boards.cpp names.
foreach(b generic-x86-64 raspberry-pi-5 jetson-orin-nano loopback)
  install(FILES ${b}/nasion.yaml ${b}/cyclonedds.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/nasion/board/${b})
endforeach()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
  set(_nasion_default_board raspberry-pi-5)
else()
  set(_nasion_default_board generic-x86-64)
endif()
set(NASION_INSTALL_BOARD ${_nasion_default_board} CACHE STRING
    "The board whose nasion.yaml and cyclonedds.xml are installed as /etc/nasion/")
install(FILES common/nasion.service DESTINATION /lib/systemd/system)
install(FILES common/99-azure-kinect.rules DESTINATION /lib/udev/rules.d)
install(FILES ${NASION_INSTALL_BOARD}/nasion.yaml ${NASION_INSTALL_BOARD}/cyclonedds.xml
        DESTINATION /etc/nasion)
