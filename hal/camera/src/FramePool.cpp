#include "nasion/hal/camera/FramePool.hpp"

#include <algorithm>

namespace nasion::hal {

namespace {
constexpr std::size_t kAlign = 64;  // cache line; keeps every image 2-byte (u16) aligned too
std::size_t roundUp(std::size_t n) {
  return (n + kAlign - 1) / kAlign * kAlign;
}
}  // namespace

FramePool::FramePool(const FrameSizes& sizes, std::size_t count)
    : m_sizes(sizes), m_count(std::clamp<std::size_t>(count, 1, kMaxBuffers)) {
  const std::size_t c = roundUp(sizes.colorBytes);
  const std::size_t d = roundUp(sizes.depthBytes);
  const std::size_t i = roundUp(sizes.irBytes);
  const std::size_t per = c + d + i;
  m_memory.reset(new std::uint8_t[per * m_count + kAlign]);
  void* raw = m_memory.get();
  std::size_t space = per * m_count + kAlign;
  auto* p = static_cast<std::uint8_t*>(std::align(kAlign, per * m_count, raw, space));
  for (std::size_t k = 0; k < kMaxBuffers; ++k) m_used[k].store(k >= m_count);
  for (std::size_t k = 0; k < m_count; ++k) {
    std::uint8_t* b = p + k * per;
    m_buffers[k] = {{b, sizes.colorBytes}, {b + c, sizes.depthBytes}, {b + c + d, sizes.irBytes}};
  }
}

FrameHandle FramePool::acquire() noexcept {
  for (std::size_t k = 0; k < m_count; ++k) {
    bool expected = false;
    if (m_used[k].compare_exchange_strong(expected, true, std::memory_order_acquire)) {
      return {this, k};
    }
  }
  m_exhausted.fetch_add(1, std::memory_order_relaxed);
  return {};
}

std::size_t FramePool::inUse() const noexcept {
  std::size_t n = 0;
  for (std::size_t k = 0; k < m_count; ++k) n += m_used[k].load(std::memory_order_relaxed) ? 1 : 0;
  return n;
}

void FramePool::release(std::size_t index) noexcept {
  m_used[index].store(false, std::memory_order_release);
}

FrameHandle& FrameHandle::operator=(FrameHandle&& o) noexcept {
  if (this != &o) {
    reset();
    m_pool = o.m_pool;
    m_index = o.m_index;
    o.m_pool = nullptr;
  }
  return *this;
}

FrameBuffer& FrameHandle::buffer() const noexcept {
  return m_pool->m_buffers[m_index];
}

void FrameHandle::reset() noexcept {
  if (m_pool != nullptr) {
    m_pool->release(m_index);
    m_pool = nullptr;
  }
}

}  // namespace nasion::hal
