#include "nasion/hal/gpio/PulsePose.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace nasion::hal::gpio {

PulsePose poseAtPulse(std::uint64_t seq, std::int64_t kernelNs, const ClockMapper& clock,
                      const core::PoseHistory& history, std::int64_t framePeriodUs) noexcept {
  PulsePose p;
  p.seq = seq;
  p.kernelNs = kernelNs;
  if (!clock.fit().valid) return p;  // no mapping yet: NoPose, not valid
  p.deviceUs = clock.toDeviceUs(kernelNs);
  const core::PoseQuery q = history.at(p.deviceUs, framePeriodUs);
  p.kind = q.kind;
  p.ref_T_head = q.pose;
  p.ageMs = static_cast<double>(q.ageUs) / 1000.0;
  p.valid = q.usable();
  return p;
}

namespace {
const char* kindName(core::PoseQuery::Kind k) {
  switch (k) {
    case core::PoseQuery::Kind::Interpolated:
      return "INTERPOLATED";
    case core::PoseQuery::Kind::Extrapolated:
      return "EXTRAPOLATED";
    case core::PoseQuery::Kind::Stale:
      return "STALE";
    case core::PoseQuery::Kind::TooOld:
      return "TOO_OLD";
    case core::PoseQuery::Kind::NoPose:
      return "NO_POSE";
  }
  return "?";
}
}  // namespace

core::Expected<std::unique_ptr<PulseLog>> PulseLog::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return core::makeError(path + ": cannot open the pulse log: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) == 0 && st.st_size == 0) {
    const std::size_t n = std::strlen(kPulseLogHeader);
    if (::write(fd, kPulseLogHeader, n) != static_cast<ssize_t>(n) || ::fdatasync(fd) != 0) {
      ::close(fd);
      return core::makeError(path + ": cannot write the pulse log: " + std::strerror(errno));
    }
  }
  return std::unique_ptr<PulseLog>(new PulseLog(fd));
}

PulseLog::~PulseLog() {
  if (m_fd >= 0) ::close(m_fd);
}

bool PulseLog::append(const PulsePose& p) noexcept {
  char line[320];
  const core::Quat& q = p.ref_T_head.rotation();
  const core::Vec3& t = p.ref_T_head.translation();
  const int n = std::snprintf(
      line, sizeof line, "%llu,%lld,%lld,%d,%s,%.3f,%.4f,%.4f,%.4f,%.9f,%.9f,%.9f,%.9f\n",
      static_cast<unsigned long long>(p.seq), static_cast<long long>(p.kernelNs),
      static_cast<long long>(p.deviceUs), p.valid ? 1 : 0, kindName(p.kind), p.ageMs, t.x(), t.y(),
      t.z(), q.w(), q.x(), q.y(), q.z());
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof line ||
      ::write(m_fd, line, static_cast<std::size_t>(n)) != n || ::fdatasync(m_fd) != 0) {
    ++m_failures;
    return false;
  }
  return true;
}

}  // namespace nasion::hal::gpio
