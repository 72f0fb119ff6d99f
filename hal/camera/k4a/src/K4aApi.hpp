// libk4a's functions, resolved at run time with dlopen, so that one binary runs on boxes with and
// without the Azure Kinect SDK (and on Orbbec's K4A wrapper, which exports the same functions).
// Every function the backend calls is listed once in NASION_K4A_FUNCTIONS; a library lacking any
// of them is refused, naming the function.
#pragma once

#include <k4a/k4a.h>

#include <string>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal::k4a {

#define NASION_K4A_FUNCTIONS(X)      \
  X(device_get_installed_count)      \
  X(device_open)                     \
  X(device_close)                    \
  X(device_get_serialnum)            \
  X(device_get_version)              \
  X(device_get_raw_calibration)      \
  X(device_get_sync_jack)            \
  X(device_start_cameras)            \
  X(device_stop_cameras)             \
  X(device_get_capture)              \
  X(capture_release)                 \
  X(capture_get_temperature_c)       \
  X(capture_get_color_image)         \
  X(capture_get_depth_image)         \
  X(capture_get_ir_image)            \
  X(image_get_buffer)                \
  X(image_get_size)                  \
  X(image_get_width_pixels)          \
  X(image_get_height_pixels)         \
  X(image_get_stride_bytes)          \
  X(image_get_device_timestamp_usec) \
  X(image_get_system_timestamp_nsec) \
  X(image_release)

struct Api {
// NOLINTNEXTLINE(bugprone-macro-parentheses): `name` is a declarator here, not an expression
#define NASION_K4A_MEMBER(name) decltype(&::k4a_##name) name = nullptr;
  NASION_K4A_FUNCTIONS(NASION_K4A_MEMBER)
#undef NASION_K4A_MEMBER
  std::string path;  // the library loaded
};

// The library named by NASION_K4A_LIBRARY, else the SDK's soname (libk4a.so.1.4, then
// libk4a.so). Loaded once per process; a failure is remembered and returned again.
core::Expected<const Api*> api();

// Loads `path` (a file or a soname) and resolves every function. For tests; the library stays
// loaded for the life of the process.
core::Expected<Api> load(const std::string& path);

}  // namespace nasion::hal::k4a
