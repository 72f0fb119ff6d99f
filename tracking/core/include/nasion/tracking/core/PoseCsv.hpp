// The Pose CSV format (docs/architecture.md, section 6): poses written by the box and ground truth
// alike. One header line, then one row per capture; these columns first and in this order, more
// may follow (ignored by the reader):
//   t_us,seq,valid,status,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz
// t_us = master device timestamp (us); valid 0/1; status a word (TRACKING, COASTING, LOST, ...;
// TRUTH in ground truth); translation (mm) and unit quaternion of ref_T_head.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/Lie.hpp"

namespace nasion::core {

inline constexpr const char* kPoseCsvHeader = "t_us,seq,valid,status,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz";

struct PoseRow {
  std::int64_t tUs = 0;
  std::uint64_t seq = 0;
  bool valid = false;
  char status[24] = {};
  Se3 ref_T_head;
};

// Errors name the source, the line and the column.
Expected<std::vector<PoseRow>> parsePoseCsv(std::string_view text, std::string_view source);
Expected<std::vector<PoseRow>> loadPoseCsv(const std::string& path);

// Formats one row (no newline) into buf; returns its length, or 0 if buf is too small.
// No allocation: usable on the publishing path.
std::size_t formatPoseRow(const PoseRow& row, char* buf, std::size_t size) noexcept;

}  // namespace nasion::core
