// Reads fixtures from tests/data (NASION_TEST_DATA_DIR is set by nasion_add_unit_test).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace nasion::core::test {

inline std::string dataPath(const std::string& relative) {
  return std::string(NASION_TEST_DATA_DIR) + "/" + relative;
}

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string readData(const std::string& relative) {
  return readFile(dataPath(relative));
}

}  // namespace nasion::core::test
