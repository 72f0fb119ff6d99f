// Maps a camera's device clock (microseconds) to the host's CLOCK_MONOTONIC (nanoseconds),
// estimated online from (device timestamp, host arrival time) pairs.
//
// Model: arrival = offset + rate * device + latency, latency >= 0 (USB transfer, driver and
// scheduling), with a long positive tail. The mapping wanted is the lower envelope: the host time
// at which a frame would arrive with the smallest latency. The fit is least squares over a window,
// repeated on the samples whose residual lies in the lowest 30 %, and the line is then shifted to
// the 5th percentile of those residuals. Drift (rate - 1, in ppm) and jitter are reported.
// Fixed window, no heap allocation after construction.
#pragma once

#include <cstdint>
#include <memory>

namespace nasion::hal {

struct ClockFit {
  bool valid = false;               // enough samples for a fit
  double driftPpm = 0.0;            // device clock rate relative to the host, minus one, in ppm
  double jitterUs = 0.0;            // spread of the inlier residuals
  std::int64_t latencyFloorUs = 0;  // not observable; 0 (the envelope is the mapping)
  std::uint64_t samples = 0;
  std::uint64_t outliers = 0;  // arrivals more than 5 ms above the envelope
};

class ClockMapper {
 public:
  explicit ClockMapper(std::size_t window = 300, std::size_t minSamples = 8);

  // Adds one pair and refits.
  void add(std::int64_t deviceUs, std::int64_t hostNs) noexcept;
  // Device time -> host CLOCK_MONOTONIC ns, and back. Meaningful once fit().valid.
  std::int64_t toHostNs(std::int64_t deviceUs) const noexcept;
  std::int64_t toDeviceUs(std::int64_t hostNs) const noexcept;
  const ClockFit& fit() const noexcept { return m_fit; }
  void reset() noexcept;

 private:
  void refit() noexcept;

  std::size_t m_window, m_min;
  std::unique_ptr<std::int64_t[]> m_device, m_host;
  std::unique_ptr<double[]> m_scratch;
  std::unique_ptr<std::uint8_t[]> m_inlier;
  std::size_t m_head = 0, m_count = 0;
  std::int64_t m_refDevice = 0, m_refHost = 0;
  double m_a = 0.0, m_b = 1000.0;  // host_ns - refHost = a + b * (device_us - refDevice)
  ClockFit m_fit;
};

}  // namespace nasion::hal
