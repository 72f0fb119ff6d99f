// libFuzzer target: glTF binaries (head scans) are outside data.
#include <cstddef>
#include <cstdint>

#include "nasion/tracking/phm/Gltf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)nasion::phm::parseGlb(std::span<const std::uint8_t>(data, size), "fuzz");
  return 0;
}
