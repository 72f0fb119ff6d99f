// Every pseudo-random number of nasion's synthetic data and benchmarks comes from here: SplitMix64
// (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014), and
// xorshift64* seeded through it for the per-pixel noise streams of the synthetic sensors. Pure
// integer arithmetic, so a seed gives the same stream on every machine and compiler (std::
// engines' distributions do not).
#pragma once

#include <cstdint>

namespace nasion::core {

// One SplitMix64 step from state x (a good 64-bit hash of x).
constexpr std::uint64_t splitMix64(std::uint64_t x) noexcept {
  std::uint64_t z = x + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

struct SplitMix64 {
  std::uint64_t state = 0;
  std::uint64_t next() noexcept {
    const std::uint64_t r = splitMix64(state);
    state += 0x9E3779B97F4A7C15ull;
    return r;
  }
  double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double symmetric() noexcept { return 2.0 * uniform() - 1.0; }                        // [-1, 1)
};

// xorshift64* (Vigna, "An experimental exploration of Marsaglia's xorshift generators,
// scrambled", ACM TOMS 42(4), 2016; shifts 12, 25, 27), its state seeded through SplitMix64 (never
// zero). One stream per (seed, device, frame) of the synthetic sensors' noise.
struct XorShift64Star {
  std::uint64_t state;
  explicit XorShift64Star(std::uint64_t seed) noexcept : state(splitMix64(seed) | 1) {}
  std::uint64_t next() noexcept {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return state * 0x2545F4914F6CDD1Dull;
  }
  double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
};

// Fibonacci hashing (Knuth, TAOCP vol. 3, 6.4): x times 2^64 / golden ratio; its high bits are a
// well-spread hash of a small integer, e.g. a vertex index.
constexpr std::uint64_t fibonacciHash(std::uint64_t x) noexcept {
  return x * 0x9E3779B97F4A7C15ull;
}

}  // namespace nasion::core
