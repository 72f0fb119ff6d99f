// A fixed pool of capture buffers, sized once at start (from the modes and a configured depth).
// Buffers travel as move-only handles and go back to the pool when the handle dies. acquire()
// and release are lock-free and allocation-free, so a capture thread may acquire while the
// tracking thread releases.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "nasion/hal/camera/Camera.hpp"

namespace nasion::hal {

struct FrameSizes {
  std::size_t colorBytes = 0;
  std::size_t depthBytes = 0;
  std::size_t irBytes = 0;
};

// One pooled buffer: room for a color, a depth and an IR image of the configured sizes.
struct FrameBuffer {
  std::span<std::uint8_t> color;
  std::span<std::uint8_t> depth;
  std::span<std::uint8_t> ir;
};

class FramePool;

class FrameHandle {
 public:
  FrameHandle() = default;
  FrameHandle(FrameHandle&& o) noexcept : m_pool(o.m_pool), m_index(o.m_index) {
    o.m_pool = nullptr;
  }
  FrameHandle& operator=(FrameHandle&& o) noexcept;
  FrameHandle(const FrameHandle&) = delete;
  FrameHandle& operator=(const FrameHandle&) = delete;
  ~FrameHandle() { reset(); }

  explicit operator bool() const noexcept { return m_pool != nullptr; }
  FrameBuffer& buffer() const noexcept;
  std::size_t index() const noexcept { return m_index; }
  void reset() noexcept;  // gives the buffer back

 private:
  friend class FramePool;
  FrameHandle(FramePool* pool, std::size_t index) noexcept : m_pool(pool), m_index(index) {}
  FramePool* m_pool = nullptr;
  std::size_t m_index = 0;
};

class FramePool {
 public:
  static constexpr std::size_t kMaxBuffers = 64;

  // Allocates `count` buffers of the given sizes; count is clamped to [1, kMaxBuffers].
  FramePool(const FrameSizes& sizes, std::size_t count);
  FramePool(const FramePool&) = delete;
  FramePool& operator=(const FramePool&) = delete;

  // A free buffer, or an empty handle when all are in use (counted in exhausted()).
  FrameHandle acquire() noexcept;

  std::size_t capacity() const noexcept { return m_count; }
  std::size_t inUse() const noexcept;
  std::uint64_t exhausted() const noexcept { return m_exhausted.load(std::memory_order_relaxed); }
  const FrameSizes& sizes() const noexcept { return m_sizes; }

 private:
  friend class FrameHandle;
  void release(std::size_t index) noexcept;

  FrameSizes m_sizes;
  std::size_t m_count;
  std::unique_ptr<std::uint8_t[]> m_memory;
  FrameBuffer m_buffers[kMaxBuffers];
  std::atomic<bool> m_used[kMaxBuffers];
  std::atomic<std::uint64_t> m_exhausted{0};
};

// A capture together with the pooled buffer its images point into.
struct PooledCapture {
  Capture capture;
  FrameHandle frame;
};

}  // namespace nasion::hal
