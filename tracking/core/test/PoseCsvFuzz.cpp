// libFuzzer target: Pose CSV files (truth.csv, poses written by other tools) are outside data.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "nasion/tracking/core/PoseCsv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nasion::core;  // NOLINT(google-build-using-namespace)
  const auto rows =
      parsePoseCsv(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  if (rows.ok()) {
    char buf[256];
    for (const PoseRow& r : *rows) {
      if (formatPoseRow(r, buf, sizeof buf) == 0) std::abort();
    }
  }
  return 0;
}
