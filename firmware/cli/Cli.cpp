#include "Cli.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace nasion::cli {

namespace {

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

bool parseNumber(const std::string& text, double& out) {
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return !text.empty() && end != nullptr && *end == '\0' && std::isfinite(out);
}

CLI::Validator within(double lo, double hi) {
  return {[lo, hi](std::string& text) {
            double v = 0;
            if (parseNumber(text, v) && v >= lo && v <= hi) return std::string();
            return "expected " + number(lo) + ".." + number(hi) + ", got '" + text + "'";
          },
          number(lo) + ".." + number(hi)};
}

CLI::Validator positive() {
  return {[](std::string& text) {
            double v = 0;
            if (parseNumber(text, v) && v > 0) return std::string();
            return "expected a positive number, got '" + text + "'";
          },
          "> 0"};
}

int usageError(const char* command, const std::string& message) {
  std::fprintf(stderr, "nasion %s: %s\n(nasion %s --help)\n", command, message.c_str(), command);
  return 2;
}

}  // namespace nasion::cli
