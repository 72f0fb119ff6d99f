// Counts heap allocations for the tests that prove a steady state allocates nothing. Linking
// nasion_test_alloc replaces the global operator new/delete of the test executable and, in the
// builds without AddressSanitizer, interposes the C allocator (malloc, calloc, realloc, free,
// aligned_alloc, posix_memalign, memalign): a symbol defined in the executable takes precedence
// over libc's for every shared library, so libjpeg's pools and Cyclone DDS's serialisation are
// counted too. ASan brings its own allocator; there the C counts stay at zero and
// mallocCountingAvailable() says so.
#pragma once

#include <cstdint>

namespace nasion::test {

// operator new calls since the last reset (all threads).
std::uint64_t allocationCount() noexcept;
void resetAllocationCount() noexcept;
// Debugging: while armed, the next allocation prints its stack (execinfo) to stderr and disarms.
void armAllocationTrap(bool armed) noexcept;

// The C allocator's calls (all threads, all libraries; operator new's own blocks excluded).
struct MallocCounts {
  std::uint64_t malloc = 0;   // malloc, calloc, aligned_alloc, posix_memalign, memalign
  std::uint64_t realloc = 0;  // realloc of a non-null block (realloc(nullptr, n) is a malloc)
  std::uint64_t free = 0;     // free of a non-null block
  std::uint64_t allocations() const noexcept { return malloc + realloc; }
  MallocCounts operator-(const MallocCounts& o) const noexcept {
    return {malloc - o.malloc, realloc - o.realloc, free - o.free};
  }
};
bool mallocCountingAvailable() noexcept;  // false under ASan
MallocCounts mallocCounts() noexcept;
// Debugging: while armed, the next C allocation prints its stack to stderr and disarms.
void armMallocTrap(bool armed) noexcept;

// Counts the allocations made while it is alive.
class AllocationScope {
 public:
  AllocationScope() noexcept : m_start(allocationCount()), m_c(mallocCounts()) {}
  std::uint64_t count() const noexcept { return allocationCount() - m_start; }
  MallocCounts c() const noexcept { return mallocCounts() - m_c; }

 private:
  std::uint64_t m_start;
  MallocCounts m_c;
};

}  // namespace nasion::test
