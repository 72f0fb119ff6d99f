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

// Who wrote a pulse log: its header, written once when the log is created.
struct PulseLogHeader {
  std::string sessionId;   // a log belongs to one session; appending to another's is refused
  std::string boxSerial;   // the master camera's serial (or the box's)
  std::string software;    // "nasion <version>"
  std::string configHash;  // of the configuration the run was started with
};

// The pulse log, a clinical record (CSV, one line per record, each written and flushed to the
// disk before the next: write + fdatasync; the directory is fsynced when the log is created, so
// a power loss loses nothing already written):
//   # nasion pulse log v2                      (then one '# key: value' line per header field)
//   record,seq,kernel_ns,wall_ns,device_us,valid,kind,age_ms,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz
//   EDGE,...   the raw edge of a pulse, written at once (kernel and wall clock; no pose yet)
//   POSE,...   the same pulse's head pose, when it is known (one frame + latency later)
//   STORM,...  an edge the storm filter did not accept as a pulse
//   CONFIRM,.. the operator confirmed the coil on target: the confirm input's edge (kind empty),
//              or a nasion/command CONFIRM (kind `dds`; kernel_ns = when the box took it)
//   RELEASE,.. a nasion/command RELEASE (kind `dds`): low until the next confirmation
// Writing may block on the disk: the appliance does it on its own thread (firmware's
// PulseIoStage), never on the gpio thread.
class PulseLog {
 public:
  enum class Record : std::uint8_t { Edge, Pose, Storm, Confirm, CommandConfirm, CommandRelease };
  // Creates the log with its header, or opens an existing log of the same session to append.
  static core::Expected<std::unique_ptr<PulseLog>> open(const std::string& path,
                                                        const PulseLogHeader& header);
  ~PulseLog();
  PulseLog(const PulseLog&) = delete;
  PulseLog& operator=(const PulseLog&) = delete;
  // One record (no heap allocation); `sync` flushes it to the disk before returning. A batch
  // of records can be written with sync only on the last.
  bool append(Record kind, const PulsePose& p, std::int64_t wallNs, bool sync = true) noexcept;
  bool append(const PulsePose& p) noexcept { return append(Record::Pose, p, 0, true); }
  bool sync() noexcept;
  std::uint64_t failures() const noexcept { return m_failures; }

 private:
  explicit PulseLog(int fd) : m_fd(fd) {}
  int m_fd;
  std::uint64_t m_failures = 0;
};

inline constexpr const char* kPulseLogMagic = "# nasion pulse log v2\n";
inline constexpr const char* kPulseLogColumns =
    "record,seq,kernel_ns,wall_ns,device_us,valid,kind,age_ms,tx_mm,ty_mm,tz_mm,qw,qx,qy,qz\n";

// CLOCK_REALTIME in nanoseconds (the wall clock of the log's rows).
std::int64_t wallClockNs() noexcept;

}  // namespace nasion::hal::gpio
