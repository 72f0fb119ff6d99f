#include "nasion/tracking/core/PoseCsv.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace nasion::core {

namespace {

constexpr const char* kColumns[11] = {"t_us",  "seq", "valid", "status", "tx_mm", "ty_mm",
                                      "tz_mm", "qw",  "qx",    "qy",     "qz"};
constexpr double kMaxQuatNormError = 1e-4;  // files print 9 decimals

// Splits a line at commas into at most `max` fields (views into the line).
std::size_t split(std::string_view line, std::string_view* fields, std::size_t max) {
  std::size_t n = 0, start = 0;
  while (n < max) {
    const std::size_t comma = line.find(',', start);
    fields[n++] = line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return n;
}

template <class T>
bool number(std::string_view f, T& out) {
  if (f.empty()) return false;
  const auto [p, ec] = std::from_chars(f.data(), f.data() + f.size(), out);
  return ec == std::errc() && p == f.data() + f.size();
}

}  // namespace

Expected<std::vector<PoseRow>> parsePoseCsv(std::string_view text, std::string_view source) {
  std::vector<PoseRow> rows;
  std::size_t lineNo = 0, pos = 0;
  bool header = false;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::string where = std::string(source) + ":" + std::to_string(lineNo) + ": ";
    std::string_view f[12];
    const std::size_t n = split(line, f, 12);
    if (!header) {
      for (std::size_t i = 0; i < 11; ++i) {
        if (i >= n || f[i] != kColumns[i]) {
          return makeError(where + "header must start with " + kPoseCsvHeader + " (column " +
                           std::to_string(i + 1) + " is '" + std::string(i < n ? f[i] : "") + "')");
        }
      }
      header = true;
      continue;
    }
    if (line.empty()) continue;
    if (n < 11)
      return makeError(where + "expected at least 11 columns, found " + std::to_string(n));
    PoseRow r;
    auto bad = [&](int col, const char* what) {
      return makeError(where + "column '" + kColumns[col] + "': " + what + " ('" +
                       std::string(f[col]) + "')");
    };
    if (!number(f[0], r.tUs)) return bad(0, "not an integer");
    if (!number(f[1], r.seq)) return bad(1, "not an unsigned integer");
    if (f[2] != "0" && f[2] != "1") return bad(2, "must be 0 or 1");
    r.valid = f[2] == "1";
    if (f[3].empty() || f[3].size() >= sizeof r.status)
      return bad(3, "must be a word of 1 to 23 characters");
    for (char c : f[3]) {
      if (!((c >= 'A' && c <= 'Z') || c == '_' || (c >= '0' && c <= '9')))
        return bad(3, "must be an upper-case word");
    }
    f[3].copy(r.status, f[3].size());
    double v[7];
    for (int i = 0; i < 7; ++i) {
      if (!number(f[4 + i], v[i]) || !std::isfinite(v[i])) return bad(4 + i, "not a finite number");
    }
    const Quat q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > kMaxQuatNormError)
      return bad(7, "the quaternion qw,qx,qy,qz is not unit");
    r.ref_T_head = Se3(q, Vec3(v[0], v[1], v[2]));
    rows.push_back(r);
  }
  if (!header) return makeError(std::string(source) + ":1: empty file (no header)");
  return rows;
}

Expected<std::vector<PoseRow>> loadPoseCsv(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parsePoseCsv(ss.str(), path);
}

std::size_t formatPoseRow(const PoseRow& r, char* buf, std::size_t size) noexcept {
  const Quat& q = r.ref_T_head.rotation();
  const Vec3& t = r.ref_T_head.translation();
  const int n =
      std::snprintf(buf, size, "%lld,%llu,%d,%s,%.4f,%.4f,%.4f,%.9f,%.9f,%.9f,%.9f",
                    static_cast<long long>(r.tUs), static_cast<unsigned long long>(r.seq),
                    r.valid ? 1 : 0, r.status, t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z());
  return n > 0 && static_cast<std::size_t>(n) < size ? static_cast<std::size_t>(n) : 0;
}

}  // namespace nasion::core
