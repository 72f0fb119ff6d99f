#include "nasion/firmware/Stage.hpp"

#include <sys/resource.h>

#include <time.h>

namespace nasion::firmware {

std::int64_t monotonicNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t RunClock::anchor(std::int64_t deviceUs) noexcept {
  std::int64_t t0 = m_deviceT0.load();
  if (t0 < 0 && m_deviceT0.compare_exchange_strong(t0, deviceUs)) return deviceUs;
  return m_deviceT0.load();
}

double cpuSeconds() noexcept {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

}  // namespace nasion::firmware
