#include "nasion/hal/camera/FramePool.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

namespace nasion::hal {
namespace {

TEST(FramePool, HandsOutEachBufferOnceAndTakesItBack) {
  FramePool pool({1000, 640 * 576 * 2, 640 * 576 * 2}, 3);
  EXPECT_EQ(pool.capacity(), 3u);
  FrameHandle a = pool.acquire(), b = pool.acquire(), c = pool.acquire();
  ASSERT_TRUE(a && b && c);
  EXPECT_NE(a.index(), b.index());
  EXPECT_NE(b.index(), c.index());
  EXPECT_EQ(pool.inUse(), 3u);
  FrameHandle d = pool.acquire();
  EXPECT_FALSE(d);
  EXPECT_EQ(pool.exhausted(), 1u);
  const std::size_t freed = b.index();
  b.reset();
  EXPECT_EQ(pool.inUse(), 2u);
  FrameHandle e = pool.acquire();
  ASSERT_TRUE(e);
  EXPECT_EQ(e.index(), freed);
  FrameHandle moved = std::move(e);
  EXPECT_FALSE(e);  // NOLINT(bugprone-use-after-move): checking the moved-from state
  EXPECT_TRUE(moved);
  EXPECT_EQ(pool.inUse(), 3u);
}

TEST(FramePool, BuffersAreSizedAlignedAndDisjoint) {
  FramePool pool({12345, 2000, 3000}, 4);
  std::vector<FrameHandle> hs;
  for (int i = 0; i < 4; ++i) hs.push_back(pool.acquire());
  for (auto& h : hs) {
    FrameBuffer& b = h.buffer();
    EXPECT_EQ(b.color.size(), 12345u);
    EXPECT_EQ(b.depth.size(), 2000u);
    EXPECT_EQ(b.ir.size(), 3000u);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.depth.data()) % 64, 0u);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b.ir.data()) % 64, 0u);
    std::fill(b.color.begin(), b.color.end(), static_cast<std::uint8_t>(h.index()));
    std::fill(b.ir.begin(), b.ir.end(), static_cast<std::uint8_t>(h.index()));
  }
  for (auto& h : hs) {  // nothing overlapped
    for (auto v : h.buffer().color) ASSERT_EQ(v, h.index());
    for (auto v : h.buffer().ir) ASSERT_EQ(v, h.index());
  }
}

TEST(FramePool, AcquireAndReleaseFromTwoThreads) {
  FramePool pool({64, 64, 64}, 4);
  std::atomic<int> held{0};
  std::atomic<bool> overflow{false};
  auto work = [&] {
    for (int i = 0; i < 20000; ++i) {
      FrameHandle h = pool.acquire();
      if (!h) continue;
      if (held.fetch_add(1) + 1 > 4) overflow = true;
      h.buffer().color[0] = static_cast<std::uint8_t>(i);
      held.fetch_sub(1);
    }
  };
  std::thread t1(work), t2(work);
  t1.join();
  t2.join();
  EXPECT_FALSE(overflow);
  EXPECT_EQ(pool.inUse(), 0u);
}

}  // namespace
}  // namespace nasion::hal
