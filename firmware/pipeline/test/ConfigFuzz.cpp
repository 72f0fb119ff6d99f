// libFuzzer target: the appliance's YAML configuration. Parsing and validating any input must
// end in a configuration or an error, never a crash, a hang or unbounded recursion.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "nasion/firmware/Config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto c = nasion::firmware::parseConfig(
      std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
  if (c.ok()) (void)nasion::firmware::validate(*c);
  return 0;
}
