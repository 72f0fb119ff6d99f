# Cross toolchain: Debian bookworm x86-64 -> aarch64 (the Raspberry Pi 5 and Jetson boxes).
# The compiler is Debian's crossbuild-essential-arm64 (aarch64-linux-gnu-g++ 12, its own libc and
# libstdc++ in /usr/aarch64-linux-gnu); the arm64 libraries nasion links come from a sysroot of
# bookworm's arm64 packages that toolchain/make-sysroot.sh extracts (the same .debs a box runs).
# Why a sysroot and not `dpkg --add-architecture arm64`: yaml-cpp, OpenIGTLink and umockdev's
# -dev packages are not Multi-Arch: same, and OpenCV's arm64 -dev packages would make apt remove
# the machine's own amd64 OpenCV; a sysroot leaves the host's packages alone.
# Tests and tools run under qemu-user: CMAKE_CROSSCOMPILING_EMULATOR for ctest, and a binfmt_misc
# entry (toolchain/run.sh cross) for the programs a test starts itself (QEMU_LD_PREFIX = sysroot).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

if(NOT NASION_AARCH64_SYSROOT)
  get_filename_component(NASION_AARCH64_SYSROOT "${CMAKE_CURRENT_LIST_DIR}/../../build/sysroot-aarch64"
                         ABSOLUTE)
endif()
set(NASION_AARCH64_SYSROOT "${NASION_AARCH64_SYSROOT}" CACHE PATH "arm64 sysroot (toolchain/make-sysroot.sh)")
if(NOT EXISTS "${NASION_AARCH64_SYSROOT}/usr/lib/aarch64-linux-gnu")
  message(FATAL_ERROR "${NASION_AARCH64_SYSROOT}: no arm64 sysroot; run toolchain/make-sysroot.sh")
endif()

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_SYSROOT "${NASION_AARCH64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${NASION_AARCH64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)  # idlc, umockdev-wrapper: the host's
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# The sysroot's shared libraries name their own dependencies (libopencv_core needs liblapack...):
# let the linker find those in the sysroot too.
set(_nasion_rpath_link
    "-Wl,-rpath-link,${NASION_AARCH64_SYSROOT}/usr/lib/aarch64-linux-gnu:${NASION_AARCH64_SYSROOT}/lib/aarch64-linux-gnu:${NASION_AARCH64_SYSROOT}/usr/lib/aarch64-linux-gnu/blas:${NASION_AARCH64_SYSROOT}/usr/lib/aarch64-linux-gnu/lapack")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${_nasion_rpath_link}")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "${_nasion_rpath_link}")

# pkg-config (libgpiod, libusb, libmatroska...) reads the sysroot's .pc files.
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${NASION_AARCH64_SYSROOT}")
set(ENV{PKG_CONFIG_LIBDIR}
    "${NASION_AARCH64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${NASION_AARCH64_SYSROOT}/usr/share/pkgconfig")

find_program(NASION_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static REQUIRED)
set(CMAKE_CROSSCOMPILING_EMULATOR "${NASION_QEMU_AARCH64};-L;${NASION_AARCH64_SYSROOT}")

# No fused multiply-add contraction: GCC contracts a*b+c into one FMA instruction on aarch64
# (x86-64's baseline has none), which rounds differently, so that the same session would track
# to poses a few ULP apart on the two architectures (unit.core.lie's exact PoseHistory check
# failed by 1e-18 rad under qemu). With contraction off both follow IEEE 754 operation by
# operation and tests/cross compares them at 1e-3 mm with room to spare.
set(CMAKE_C_FLAGS_INIT "-ffp-contract=off")
set(CMAKE_CXX_FLAGS_INIT "-ffp-contract=off")
