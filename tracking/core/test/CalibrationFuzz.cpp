// libFuzzer target: calibration.json parser, and per-mode conversion of whatever it accepts.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "nasion/tracking/core/Calibration.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nasion::core;  // NOLINT(google-build-using-namespace)
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto cal = parseK4aCalibration(text, "fuzz");
  if (!cal.ok()) return 0;
  for (DepthMode m : kAllDepthModes) {
    const auto K = depthModeIntrinsics(cal->depth, m);
    if (!K.ok()) break;
    Vec3 p;
    Vec2 uv;
    if (unproject(*K, Vec2(K->width / 2.0, K->height / 2.0), 700.0, p)) (void)project(*K, p, uv);
  }
  for (ColorResolution r : kAllColorResolutions) {
    const auto K = colorModeIntrinsics(cal->color, r);
    if (!K.ok()) break;
    Vec3 p;
    Vec2 uv;
    if (unproject(*K, Vec2(0, 0), 700.0, p)) (void)project(*K, p, uv);
  }
  (void)parseK4aCalibration(toK4aCalibrationJson(*cal), "fuzz-rewritten");
  return 0;
}
