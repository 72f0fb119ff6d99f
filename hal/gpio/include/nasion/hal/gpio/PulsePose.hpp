// The head pose at a TMS pulse, and the per-session pulse log.
#pragma once

#include <cstdint>
#include <string>

#include "nasion/hal/clock/ClockMapper.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/core/PoseHistory.hpp"

namespace nasion::hal::gpio {

struct PulsePose {
  std::uint64_t seq = 0;
  std::int64_t kernelNs = 0;  // the edge, CLOCK_MONOTONIC
  std::int64_t deviceUs = 0;  // the same instant on the master's device clock
  core::PoseQuery::Kind kind = core::PoseQuery::Kind::NoPose;
  core::Se3 ref_T_head;
  double ageMs = 0.0;  // pulse time minus the newest pose used
  bool valid = false;  // interpolated, or extrapolated by at most one frame period
};

// Maps the pulse's kernel timestamp to device time (ClockMapper), then asks the pose history:
// slerp between the bracketing poses, or extrapolation by at most one frame period; anything
// else is published as not valid.
PulsePose poseAtPulse(std::uint64_t seq, std::int64_t kernelNs, const ClockMapper& clock,
                      const core::PoseHistory& history, std::int64_t framePeriodUs) noexcept;

// Appends one CSV line per pulse and flushes it to the disk (write + fdatasync), so a power loss
// loses nothing already logged. Columns:
//   seq,kernel_ns,device_us,valid,kind,age_ms,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz
class PulseLog {
 public:
  static core::Expected<std::unique_ptr<PulseLog>> open(const std::string& path);
  ~PulseLog();
  bool append(const PulsePose& p) noexcept;  // no heap allocation
  std::uint64_t failures() const noexcept { return m_failures; }

 private:
  explicit PulseLog(int fd) : m_fd(fd) {}
  int m_fd;
  std::uint64_t m_failures = 0;
};

inline constexpr const char* kPulseLogHeader =
    "seq,kernel_ns,device_us,valid,kind,age_ms,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz\n";

}  // namespace nasion::hal::gpio
