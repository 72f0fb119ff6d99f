// Field access for JSON documents from outside (calibration.json, rig.json): every accessor checks
// type and range and, on failure, throws FieldError naming the JSON path of the field. Private to
// tracking/core; the public parsers catch FieldError and return an Error.
#pragma once

#include <array>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

#include "nasion/tracking/core/Expected.hpp"

namespace nasion::core::json_fields {

using nlohmann::json;

// Thrown only inside the parsers and turned into an Error at their API boundary (start-up code).
struct FieldError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] inline void fail(const std::string& path, const std::string& what) {
  throw FieldError(path + ": " + what);
}

inline std::string join(const std::string& path, const char* key) {
  return path.empty() ? std::string(key) : path + "." + key;
}

inline const json& member(const json& obj, const std::string& path, const char* key) {
  if (!obj.is_object()) fail(path.empty() ? "(document)" : path, "expected an object");
  const auto it = obj.find(key);
  if (it == obj.end()) fail(join(path, key), "missing");
  return *it;
}

inline double number(const json& v, const std::string& path) {
  if (!v.is_number()) fail(path, "expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(path, "not finite");
  return d;
}

inline int integer(const json& v, const std::string& path, int lo, int hi) {
  const double d = number(v, path);
  if (d != std::floor(d) || d < lo || d > hi) {
    fail(path, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                   "], found " + v.dump());
  }
  return static_cast<int>(d);
}

template <std::size_t N>
std::array<double, N> numbers(const json& v, const std::string& path) {
  if (!v.is_array() || v.size() != N) {
    fail(path, "expected " + std::to_string(N) + " numbers, found " +
                   (v.is_array() ? std::to_string(v.size()) : std::string(v.type_name())));
  }
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = number(v[i], path + "[" + std::to_string(i) + "]");
  return out;
}

// Parses a whole document. Syntax errors name the byte offset; numbers that overflow a double
// (nlohmann reports them as out_of_range, not parse_error: found by the fuzzer) name the field
// text. `where` prefixes the message ("file: ").
inline Expected<json> parseDocument(std::string_view text, const std::string& where) {
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    return makeError(where + "not valid JSON at byte " + std::to_string(e.byte));
  } catch (const json::exception& e) {
    return makeError(where + "not valid JSON: " + e.what());
  }
}

}  // namespace nasion::core::json_fields
