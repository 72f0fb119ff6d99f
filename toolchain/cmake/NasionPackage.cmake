# The Debian package of the box (CPack's DEB generator): `toolchain/run.sh deb`, or in a build
# tree `cpack -G DEB`. What it holds is the install() rules of the units (firmware/cli: the
# binary; tracking/landmarks: the BlazeFace model; board/: the unit, the udev rules, the boards'
# examples and /etc/nasion/); the maintainer scripts are board/common/deb/. docs/deploy.md.
# `cpack` installs what is built, not everything: a cross tree builds nasion and its unit tests.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY TRUE)
set(CPACK_PACKAGE_NAME nasion)
set(CPACK_PACKAGE_VENDOR "nasion")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # nasion_<version>_<arch>.deb
if(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE amd64)
endif()
set(NASION_DEB_MAINTAINER "nasion developers <nasion@example.org>" CACHE STRING
    "The Debian package's Maintainer (the clinic's or the vendor's address)")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${NASION_DEB_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "markerless head tracker for TMS neuronavigation")
# The extended description, in lines of at most 80 characters (CPack indents them).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "nasion tracks the 6-DoF pose of a seated patient's head with two Azure Kinect
DK cameras, without markers, and streams it over DDS to neuronavigation
software. It timestamps TMS pulses on a GPIO input and drives an interlock
output. This package holds the appliance (nasion run, the systemd service
nasion), its command-line tools, the udev rules for the cameras and GPIO, the
example configurations of the supported boards, and the technician's manual.")
# The Debian runtime packages by name: the same names on amd64 and arm64. One per shared library
# the binary needs (toolchain/test-package.sh checks that every NEEDED entry is covered);
# libdlib-data holds the 68-point landmark model the tracker loads from /usr/share/dlib.
set(NASION_DEB_DEPENDS
    "libc6 (>= 2.36), libstdc++6 (>= 12), libgcc-s1"
    "libopencv-core406, libopencv-imgproc406, libopencv-dnn406, libopencv-calib3d406"
    "libopencv-imgcodecs406, libopencv-contrib406"
    "libdlib19.1, libdlib-data, libblas3 | libblas.so.3, liblapack3 | liblapack.so.3"
    "libddsc0debian, libyaml-cpp0.7, libmatroska7, libebml5, libjpeg62-turbo"
    "libopenigtlink1.11, libusb-1.0-0, libgpiod2"
    "adduser, init-system-helpers (>= 1.52)")
list(JOIN NASION_DEB_DEPENDS ", " CPACK_DEBIAN_PACKAGE_DEPENDS)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)  # by name (above): dpkg-shlibdeps cannot see the arm64 sysroot

# conffiles: dpkg keeps a technician's edits on upgrade and asks before replacing them.
set(_nasion_deb "${PROJECT_BINARY_DIR}/deb")
file(WRITE "${_nasion_deb}/conffiles" "/etc/nasion/nasion.yaml\n/etc/nasion/cyclonedds.xml\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${_nasion_deb}/conffiles;${PROJECT_SOURCE_DIR}/board/common/deb/postinst;${PROJECT_SOURCE_DIR}/board/common/deb/prerm;${PROJECT_SOURCE_DIR}/board/common/deb/postrm")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

# /usr/share/doc/nasion: copyright (machine-readable) and the changelog of a native package.
install(FILES "${PROJECT_SOURCE_DIR}/board/common/deb/copyright" DESTINATION ${CMAKE_INSTALL_DOCDIR})
string(TIMESTAMP _nasion_date "%a, %d %b %Y %H:%M:%S +0000" UTC)
file(WRITE "${_nasion_deb}/changelog"
     "nasion (${PROJECT_VERSION}) bookworm; urgency=medium\n\n"
     "  * Package of the nasion appliance (source: the nasion repository).\n\n"
     " -- ${CPACK_DEBIAN_PACKAGE_MAINTAINER}  ${_nasion_date}\n")
execute_process(COMMAND gzip -9n -c "${_nasion_deb}/changelog"
                OUTPUT_FILE "${_nasion_deb}/changelog.gz" COMMAND_ERROR_IS_FATAL ANY)
install(FILES "${_nasion_deb}/changelog.gz" "${PROJECT_SOURCE_DIR}/docs/deploy.md"
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
# Each lintian tag the package still has, with the reason it stays.
install(FILES "${PROJECT_SOURCE_DIR}/board/common/deb/lintian-overrides"
        DESTINATION ${CMAKE_INSTALL_DATADIR}/lintian/overrides RENAME nasion)

include(CPack)
