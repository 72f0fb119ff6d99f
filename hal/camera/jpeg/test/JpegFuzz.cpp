// libFuzzer target: MJPEG frames from recordings are outside data.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "nasion/hal/camera/jpeg/Jpeg.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nasion::hal::jpeg;  // NOLINT(google-build-using-namespace)
  static Decoder decoder;
  static std::vector<std::uint8_t> out(1024 * 1024 * 3);
  const std::span<const std::uint8_t> in(data, size);
  ImageInfo info;
  if (!decoder.info(in, info)) return 0;
  const int stride = 1024 * 3;
  (void)decoder.decode(in, PixelFormat::Rgb24, out.data(), out.size(), stride);
  (void)decoder.decodeScaled(in, 4, PixelFormat::Gray8, out.data(), out.size(), 1024);
  (void)decoder.decodeRegion(in, Rect{info.width / 4, info.height / 4, 64, 64}, PixelFormat::Rgb24,
                             out.data(), out.size(), stride);
  return 0;
}
