// libFuzzer target: rig.json parser; whatever it accepts must serialise and parse again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "nasion/tracking/core/Rig.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nasion::core;  // NOLINT(google-build-using-namespace)
  const auto rig = parseRig(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  if (rig.ok() && !parseRig(serializeRig(*rig), "fuzz-rewritten").ok()) std::abort();
  return 0;
}
