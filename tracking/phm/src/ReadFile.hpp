// Reads a whole file into memory (private to tracking/phm: PHM and glTF loaders).
#pragma once

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::phm::detail {

inline core::Expected<std::vector<std::uint8_t>> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return core::makeError(path + ": cannot open");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(in.tellg()));
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()))) {
    return core::makeError(path + ": read failed");
  }
  return bytes;
}

}  // namespace nasion::phm::detail
