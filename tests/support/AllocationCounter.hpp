// Counts heap allocations made through the global operator new (every form), for the tests that
// prove a steady state allocates nothing. Linking nasion_test_alloc replaces the global
// operator new/delete of the test executable.
#pragma once

#include <cstdint>

namespace nasion::test {

// Allocations since the last reset (all threads).
std::uint64_t allocationCount() noexcept;
void resetAllocationCount() noexcept;
// Debugging: while armed, the next allocation prints its stack (execinfo) to stderr and disarms.
void armAllocationTrap(bool armed) noexcept;

// Counts the allocations made while it is alive.
class AllocationScope {
 public:
  AllocationScope() noexcept : m_start(allocationCount()) {}
  std::uint64_t count() const noexcept { return allocationCount() - m_start; }

 private:
  std::uint64_t m_start;
};

}  // namespace nasion::test
