#include "nasion/hal/clock/ClockMapper.hpp"

#include <gtest/gtest.h>

#include <random>

namespace nasion::hal {
namespace {

// A device clock running 50 ppm fast, arrivals 1 ms late plus exponential jitter and 5 %
// scheduling outliers of 20 ms.
struct SimulatedCamera {
  double driftPpm = 50.0;
  std::int64_t hostAtZeroNs = 5'000'000'000;
  std::mt19937 rng{3};
  std::exponential_distribution<double> jitterUs{1.0 / 300.0};
  std::uniform_real_distribution<double> u{0.0, 1.0};

  // True host time of device instant d (µs).
  std::int64_t trueHostNs(std::int64_t d) const {
    return hostAtZeroNs +
           static_cast<std::int64_t>(static_cast<double>(d) * 1000.0 / (1.0 + driftPpm * 1e-6));
  }
  std::int64_t arrivalNs(std::int64_t d) {
    double lateUs = 1000.0 + jitterUs(rng);
    if (u(rng) < 0.05) lateUs += 20'000.0;
    return trueHostNs(d) + static_cast<std::int64_t>(lateUs * 1000.0);
  }
};

TEST(ClockMapper, FindsTheEnvelopeAndTheDriftDespiteOutliers) {
  SimulatedCamera cam;
  ClockMapper m(300);
  for (int k = 0; k < 900; ++k) {
    const std::int64_t d = 1'000'000 + k * 33'333;
    m.add(d, cam.arrivalNs(d));
  }
  ASSERT_TRUE(m.fit().valid);
  EXPECT_NEAR(m.fit().driftPpm, -cam.driftPpm / (1 + cam.driftPpm * 1e-6), 3.0);
  // The mapping is the fastest-arrival envelope: true host time + the 1 ms floor, within 100 µs.
  for (std::int64_t d : {10'000'000LL, 25'000'000LL, 30'900'000LL}) {
    const double errUs =
        static_cast<double>(m.toHostNs(d) - (cam.trueHostNs(d) + 1'000'000)) / 1000.0;
    EXPECT_LT(std::abs(errUs), 100.0) << d;
    EXPECT_NEAR(static_cast<double>(m.toDeviceUs(m.toHostNs(d))), static_cast<double>(d), 1.0);
  }
  EXPECT_GT(m.fit().outliers, 20u);
  EXPECT_LT(m.fit().outliers, 90u);
  EXPECT_LT(m.fit().jitterUs, 200.0);
}

TEST(ClockMapper, NeedsEnoughSamplesAndResets) {
  ClockMapper m(100, 8);
  for (int k = 0; k < 7; ++k) m.add(k * 33'333, 1'000'000'000 + k * 33'333'000LL);
  EXPECT_FALSE(m.fit().valid);
  m.add(7 * 33'333, 1'000'000'000 + 7 * 33'333'000LL);
  EXPECT_TRUE(m.fit().valid);
  EXPECT_NEAR(m.fit().driftPpm, 0.0, 1e-6);
  EXPECT_EQ(m.toHostNs(3 * 33'333), 1'000'000'000 + 3 * 33'333'000LL);
  m.reset();
  EXPECT_FALSE(m.fit().valid);
}

TEST(ClockMapper, FollowsADriftChangeWithinAWindow) {
  SimulatedCamera cam;
  ClockMapper m(200);
  std::int64_t d = 0;
  for (int k = 0; k < 400; ++k, d += 33'333) m.add(d, cam.arrivalNs(d));
  cam.driftPpm = -20.0;  // e.g. the device warmed up
  cam.hostAtZeroNs = cam.hostAtZeroNs +
                     static_cast<std::int64_t>(static_cast<double>(d) * 1000.0 / (1 + 50e-6)) -
                     static_cast<std::int64_t>(static_cast<double>(d) * 1000.0 / (1 - 20e-6));
  for (int k = 0; k < 400; ++k, d += 33'333) m.add(d, cam.arrivalNs(d));
  // 200 samples over 6.7 s with ~30 us of envelope noise: the slope is known to ~2 ppm (1 sigma).
  EXPECT_NEAR(m.fit().driftPpm, 20.0, 6.0);
}

}  // namespace
}  // namespace nasion::hal
