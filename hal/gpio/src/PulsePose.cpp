#include "nasion/hal/gpio/PulsePose.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>

namespace nasion::hal::gpio {

PulsePose poseAtPulse(std::uint64_t seq, std::int64_t kernelNs, const ClockMapper& clock,
                      const core::PoseHistory& history, std::int64_t framePeriodUs) noexcept {
  PulsePose p;
  p.seq = seq;
  p.kernelNs = kernelNs;
  if (!clock.fit().valid) return p;  // no mapping yet: NoPose, not valid
  p.deviceUs = clock.toDeviceUs(kernelNs);
  // Bracketing poses more than a frame period and a half apart (a dropped frame between them)
  // are not interpolated across.
  const core::PoseQuery q = history.at(p.deviceUs, framePeriodUs, framePeriodUs * 3 / 2);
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

namespace {

std::string isoUtc(std::int64_t wallNs) {
  const std::time_t t = static_cast<std::time_t>(wallNs / 1'000'000'000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

// A header value must stay on its line.
std::string oneLine(std::string v) {
  for (char& c : v)
    if (c == '\n' || c == '\r') c = ' ';
  return v;
}

// The session id an existing log names, or an error that says why it is not a v2 log.
core::Expected<std::string> sessionOf(const std::string& path, int fd) {
  char buf[4096];
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n < 0) return core::makeError(path + ": cannot read the pulse log: " + std::strerror(errno));
  const std::string head(buf, static_cast<std::size_t>(n));
  if (head.rfind(kPulseLogMagic, 0) != 0)
    return core::makeError(path + ": offset 0: not a nasion pulse log v2 (its first line is not '" +
                           std::string(kPulseLogMagic, std::strlen(kPulseLogMagic) - 1) +
                           "'); give gpio.pulse_log a new file");
  const std::string key = "\n# session_id: ";
  const std::size_t at = head.find(key);
  if (at == std::string::npos) return core::makeError(path + ": the header has no session_id line");
  const std::size_t from = at + key.size();
  return head.substr(from, head.find('\n', from) - from);
}

bool writeAll(int fd, const std::string& s) {
  return ::write(fd, s.data(), s.size()) == static_cast<ssize_t>(s.size());
}

// The directory entry of a new file survives a power loss only once the directory is synced.
bool syncDirectoryOf(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "."
                          : slash == 0               ? "/"
                                                     : path.substr(0, slash);
  const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (d < 0) return false;
  const bool ok = ::fsync(d) == 0;
  ::close(d);
  return ok;
}

}  // namespace

std::int64_t wallClockNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

core::Expected<std::unique_ptr<PulseLog>> PulseLog::open(const std::string& path,
                                                         const PulseLogHeader& header) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return core::makeError(path + ": cannot open the pulse log: " + std::strerror(errno));
  std::unique_ptr<PulseLog> log(new PulseLog(fd));
  struct stat st {};
  if (::fstat(fd, &st) != 0)
    return core::makeError(path + ": cannot stat the pulse log: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return core::makeError(path + ": the pulse log is not a regular file");
  if (st.st_size > 0) {
    auto session = sessionOf(path, fd);
    if (!session.ok()) return session.error();
    if (*session != oneLine(header.sessionId))
      return core::makeError(path + ": this pulse log belongs to session '" + *session +
                             "', not to this run's '" + header.sessionId +
                             "': refusing to append to another session's clinical record (give "
                             "gpio.pulse_log a new file, or session.id '" +
                             *session + "' to continue that session)");
    return log;
  }
  std::string h = kPulseLogMagic;
  h += "# session_id: " + oneLine(header.sessionId) + "\n";
  h += "# created_wall: " + isoUtc(wallClockNs()) + "\n";
  h += "# box_serial: " + oneLine(header.boxSerial) + "\n";
  h += "# software: " + oneLine(header.software) + "\n";
  h += "# config_hash: " + oneLine(header.configHash) + "\n";
  h += kPulseLogColumns;
  if (!writeAll(fd, h) || ::fdatasync(fd) != 0 || !syncDirectoryOf(path))
    return core::makeError(path + ": cannot write the pulse log: " + std::strerror(errno));
  return log;
}

PulseLog::~PulseLog() {
  if (m_fd >= 0) ::close(m_fd);
}

bool PulseLog::sync() noexcept {
  if (::fdatasync(m_fd) == 0) return true;
  ++m_failures;
  return false;
}

bool PulseLog::append(Record kind, const PulsePose& p, std::int64_t wallNs, bool sync) noexcept {
  char line[360];
  int n = 0;
  const long long seq = static_cast<long long>(p.seq);
  if (kind == Record::Pose) {
    const core::Quat& q = p.ref_T_head.rotation();
    const core::Vec3& t = p.ref_T_head.translation();
    n = std::snprintf(line, sizeof line,
                      "POSE,%lld,%lld,%lld,%lld,%d,%s,%.3f,%.4f,%.4f,%.4f,%.9f,%.9f,%.9f,%.9f\n",
                      seq, static_cast<long long>(p.kernelNs), static_cast<long long>(wallNs),
                      static_cast<long long>(p.deviceUs), p.valid ? 1 : 0, kindName(p.kind),
                      p.ageMs, t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z());
  } else {
    const bool command = kind == Record::CommandConfirm || kind == Record::CommandRelease;
    n = std::snprintf(line, sizeof line, "%s,%lld,%lld,%lld,,,%s,,,,,,,,\n",
                      kind == Record::Edge             ? "EDGE"
                      : kind == Record::Storm          ? "STORM"
                      : kind == Record::CommandRelease ? "RELEASE"
                                                       : "CONFIRM",
                      seq, static_cast<long long>(p.kernelNs), static_cast<long long>(wallNs),
                      command ? "dds" : "");
  }
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof line ||
      ::write(m_fd, line, static_cast<std::size_t>(n)) != n || (sync && ::fdatasync(m_fd) != 0)) {
    ++m_failures;
    return false;
  }
  return true;
}

}  // namespace nasion::hal::gpio
