#include "AllocationCounter.hpp"

#include <execinfo.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

// AddressSanitizer replaces the C allocator itself: there only operator new is counted.
#if defined(__SANITIZE_ADDRESS__)
#define NASION_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define NASION_COUNT_MALLOC 0
#endif
#endif
#ifndef NASION_COUNT_MALLOC
#define NASION_COUNT_MALLOC 1
#endif

#if NASION_COUNT_MALLOC
// glibc's allocator under its own names (exported for allocator replacements such as this one):
// the interposed functions below count, then forward here.
extern "C" {
void* __libc_malloc(std::size_t n);                       // NOLINT(bugprone-reserved-identifier)
void* __libc_calloc(std::size_t k, std::size_t n);        // NOLINT(bugprone-reserved-identifier)
void* __libc_realloc(void* p, std::size_t n);             // NOLINT(bugprone-reserved-identifier)
void __libc_free(void* p);                                // NOLINT(bugprone-reserved-identifier)
void* __libc_memalign(std::size_t align, std::size_t n);  // NOLINT(bugprone-reserved-identifier)
}
#endif

namespace {
std::atomic<std::uint64_t> g_count{0};
std::atomic<bool> g_trap{false};
std::atomic<std::uint64_t> g_malloc{0}, g_realloc{0}, g_free{0};
std::atomic<bool> g_mallocTrap{false};
thread_local bool t_inTrap = false;  // backtrace() may allocate (it loads libgcc_s once)

void printStack() noexcept {
  if (t_inTrap) return;
  t_inTrap = true;
  void* frames[48];
  const int depth = backtrace(frames, 48);
  backtrace_symbols_fd(frames, depth, 2);
  t_inTrap = false;
}

void* rawAlloc(std::size_t n, std::size_t align) noexcept {
#if NASION_COUNT_MALLOC
  return align <= alignof(std::max_align_t) ? __libc_malloc(n) : __libc_memalign(align, n);
#else
  return align <= alignof(std::max_align_t)
             ? std::malloc(n)
             : std::aligned_alloc(align, (n + align - 1) / align * align);
#endif
}

void rawFree(void* p) noexcept {
#if NASION_COUNT_MALLOC
  __libc_free(p);
#else
  std::free(p);
#endif
}

void* allocate(std::size_t n, std::size_t align) {
  g_count.fetch_add(1, std::memory_order_relaxed);
  if (g_trap.exchange(false, std::memory_order_relaxed)) printStack();
  if (n == 0) n = 1;
  void* p = rawAlloc(n, align);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

#if NASION_COUNT_MALLOC
void countMalloc(std::atomic<std::uint64_t>& counter) noexcept {
  counter.fetch_add(1, std::memory_order_relaxed);
  if (g_mallocTrap.load(std::memory_order_relaxed) && !t_inTrap &&
      g_mallocTrap.exchange(false, std::memory_order_relaxed))
    printStack();
}
#endif
}  // namespace

namespace nasion::test {
std::uint64_t allocationCount() noexcept {
  return g_count.load(std::memory_order_relaxed);
}
void resetAllocationCount() noexcept {
  g_count.store(0);
}
void armAllocationTrap(bool armed) noexcept {
  g_trap.store(armed);
}
bool mallocCountingAvailable() noexcept {
  return NASION_COUNT_MALLOC != 0;
}
MallocCounts mallocCounts() noexcept {
  return {g_malloc.load(std::memory_order_relaxed), g_realloc.load(std::memory_order_relaxed),
          g_free.load(std::memory_order_relaxed)};
}
void armMallocTrap(bool armed) noexcept {
  g_mallocTrap.store(armed);
}
}  // namespace nasion::test

#if NASION_COUNT_MALLOC
// The C allocator, interposed (glibc supports replacing it: "Replacing malloc" in its manual).
extern "C" {
void* malloc(std::size_t n) noexcept {
  countMalloc(g_malloc);
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) noexcept {
  countMalloc(g_malloc);
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  countMalloc(p == nullptr ? g_malloc : g_realloc);
  return __libc_realloc(p, n);
}
void free(void* p) noexcept {
  if (p != nullptr) g_free.fetch_add(1, std::memory_order_relaxed);
  __libc_free(p);
}
void* aligned_alloc(std::size_t align, std::size_t n) noexcept {
  countMalloc(g_malloc);
  return __libc_memalign(align, n);
}
void* memalign(std::size_t align, std::size_t n) noexcept {
  countMalloc(g_malloc);
  return __libc_memalign(align, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) noexcept {
  if (align < sizeof(void*) || (align & (align - 1)) != 0) return EINVAL;
  countMalloc(g_malloc);
  void* p = __libc_memalign(align, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}
#endif

void* operator new(std::size_t n) {
  return allocate(n, alignof(std::max_align_t));
}
void* operator new[](std::size_t n) {
  return allocate(n, alignof(std::max_align_t));
}
void* operator new(std::size_t n, std::align_val_t a) {
  return allocate(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return allocate(n, static_cast<std::size_t>(a));
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n, alignof(std::max_align_t));
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
  return operator new(n, t);
}
void operator delete(void* p) noexcept {
  rawFree(p);
}
void operator delete[](void* p) noexcept {
  rawFree(p);
}
void operator delete(void* p, std::size_t) noexcept {
  rawFree(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  rawFree(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  rawFree(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  rawFree(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  rawFree(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  rawFree(p);
}
