// libFuzzer target: PHM files are outside data.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "nasion/tracking/phm/Phm.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto m = nasion::phm::parsePhm(std::span<const std::uint8_t>(data, size), "fuzz");
  if (m.ok()) {  // whatever parses must serialise and parse again, and validate or be refused
    (void)nasion::phm::validatePhm(*m, "fuzz");
    auto again = nasion::phm::serializePhm(*m);
    if (again.ok() && !nasion::phm::parsePhm(*again, "fuzz-rewritten").ok()) std::abort();
  }
  return 0;
}
