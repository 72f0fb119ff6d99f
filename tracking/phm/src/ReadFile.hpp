// Reads a whole file into memory (private to tracking/phm: PHM and glTF loaders). Only regular
// files, and at most kMaxFileBytes: a directory, a FIFO or a device has no size to trust (tellg
// on a directory gives a huge or failed position), and no head model is anywhere near 1 GiB.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::phm::detail {

inline constexpr std::uint64_t kMaxFileBytes = std::uint64_t{1} << 30;

inline core::Expected<std::vector<std::uint8_t>> readFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return core::makeError(path + ": cannot open");
  if (fs::is_directory(st)) return core::makeError(path + ": is a directory, not a file");
  if (!fs::is_regular_file(st)) return core::makeError(path + ": not a regular file");
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec) return core::makeError(path + ": cannot read its size: " + ec.message());
  if (size > kMaxFileBytes) {
    return core::makeError(path + ": " + std::to_string(size) + " bytes, larger than the " +
                           std::to_string(kMaxFileBytes) + " a head model may be");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::makeError(path + ": cannot open");
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()))) {
    return core::makeError(path + ": read failed (the file changed while it was read?)");
  }
  return bytes;
}

}  // namespace nasion::phm::detail
