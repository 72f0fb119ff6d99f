#include "nasion/hal/camera/jpeg/Jpeg.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "AllocationCounter.hpp"

namespace nasion::hal::jpeg {
namespace {

// A smooth colour pattern with some texture: JPEG keeps it well, so decoded pixels can be
// compared with the source.
std::vector<std::uint8_t> pattern(int w, int h) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * w + x) * 3];
      p[0] = static_cast<std::uint8_t>(128 + 100 * std::sin(x * 0.05));
      p[1] = static_cast<std::uint8_t>(128 + 100 * std::cos(y * 0.07));
      p[2] = static_cast<std::uint8_t>((x + y) / 4 % 256);
    }
  }
  return rgb;
}

double meanAbsDiff(const std::uint8_t* a, int strideA, const std::uint8_t* b, int strideB, int w,
                   int h, int bpp) {
  double sum = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w * bpp; ++x) sum += std::abs(a[y * strideA + x] - b[y * strideB + x]);
  }
  return sum / (static_cast<double>(w) * h * bpp);
}

TEST(Jpeg, FullDecodeReproducesTheImage) {
  const int w = 320, h = 240;
  const auto rgb = pattern(w, h);
  const auto jpg = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 95);
  Decoder d;
  ImageInfo info;
  ASSERT_TRUE(d.info(jpg, info));
  EXPECT_EQ(info.width, w);
  EXPECT_EQ(info.height, h);
  EXPECT_EQ(info.components, 3);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
  for (int round = 0; round < 3; ++round) {  // the decoder is reusable
    const auto r = d.decode(jpg, PixelFormat::Rgb24, out.data(), out.size(), w * 3);
    ASSERT_EQ(r.status, DecodeStatus::Ok) << d.lastError();
    EXPECT_EQ(r.width, w);
    EXPECT_EQ(r.height, h);
    EXPECT_LT(meanAbsDiff(out.data(), w * 3, rgb.data(), w * 3, w, h, 3), 3.0);
  }
  std::vector<std::uint8_t> gray(static_cast<std::size_t>(w) * h);
  EXPECT_EQ(d.decode(jpg, PixelFormat::Gray8, gray.data(), gray.size(), w).status,
            DecodeStatus::Ok);
}

TEST(Jpeg, ScaledDecodeHasTheScaledSize) {
  const int w = 320, h = 240;
  const auto rgb = pattern(w, h);
  const auto jpg = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 95);
  Decoder d;
  for (int den : {2, 4, 8}) {
    std::vector<std::uint8_t> out(static_cast<std::size_t>(w / den) * (h / den) * 3);
    const auto r =
        d.decodeScaled(jpg, den, PixelFormat::Rgb24, out.data(), out.size(), w / den * 3);
    ASSERT_EQ(r.status, DecodeStatus::Ok) << den;
    EXPECT_EQ(r.width, w / den);
    EXPECT_EQ(r.height, h / den);
    // Each output pixel is close to the source pixel at the centre of its block.
    double sum = 0;
    for (int y = 0; y < r.height; ++y) {
      for (int x = 0; x < r.width; ++x) {
        const int sx = x * den + den / 2, sy = y * den + den / 2;
        sum += std::abs(out[(y * r.width + x) * 3] - rgb[(sy * w + sx) * 3]);
      }
    }
    EXPECT_LT(sum / (r.width * r.height), 8.0) << den;
  }
  std::vector<std::uint8_t> out(100);
  EXPECT_EQ(d.decodeScaled(jpg, 3, PixelFormat::Rgb24, out.data(), out.size(), 30).status,
            DecodeStatus::BadRequest);
}

TEST(Jpeg, RegionDecodeMatchesTheFullDecode) {
  const int w = 640, h = 480;
  const auto rgb = pattern(w, h);
  const auto jpg = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 90);
  Decoder d;
  std::vector<std::uint8_t> full(static_cast<std::size_t>(w) * h * 3);
  ASSERT_EQ(d.decode(jpg, PixelFormat::Rgb24, full.data(), full.size(), w * 3).status,
            DecodeStatus::Ok);
  const Rect roi{203, 117, 150, 90};
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
  const auto r = d.decodeRegion(jpg, roi, PixelFormat::Rgb24, out.data(), out.size(), w * 3);
  ASSERT_EQ(r.status, DecodeStatus::Ok) << d.lastError();
  // The decoded region contains the request, starting at an iMCU boundary at or left of it.
  EXPECT_LE(r.region.x, roi.x);
  EXPECT_GT(r.region.x, roi.x - 16);
  EXPECT_EQ(r.region.x % 8, 0);
  EXPECT_EQ(r.region.y, roi.y);
  EXPECT_GE(r.region.x + r.region.width, roi.x + roi.width);
  EXPECT_EQ(r.region.height, roi.height);
  // Same pixels as the full decode (fancy upsampling may differ by a level at the crop edge).
  const double diff = meanAbsDiff(
      out.data(), w * 3, &full[(static_cast<std::size_t>(r.region.y) * w + r.region.x) * 3], w * 3,
      r.width, r.height, 3);
  EXPECT_LT(diff, 0.5);
  // Clipped to the image.
  const auto edge =
      d.decodeRegion(jpg, Rect{600, 450, 100, 100}, PixelFormat::Gray8, out.data(), out.size(), w);
  ASSERT_EQ(edge.status, DecodeStatus::Ok);
  EXPECT_EQ(edge.region.y + edge.region.height, h);
  EXPECT_EQ(edge.region.x + edge.region.width, w);
  EXPECT_EQ(d.decodeRegion(jpg, Rect{700, 0, 10, 10}, PixelFormat::Gray8, out.data(), out.size(), w)
                .status,
            DecodeStatus::BadRequest);
}

TEST(Jpeg, RegionDecodeCutsAtRestartMarkers) {
  const int w = 640, h = 480;
  const auto rgb = pattern(w, h);
  Decoder d;
  for (int restartRows : {1, 2, 3}) {
    SCOPED_TRACE(restartRows);
    const auto jpg = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 90, restartRows);
    std::vector<std::uint8_t> full(static_cast<std::size_t>(w) * h * 3);
    ASSERT_EQ(d.decode(jpg, PixelFormat::Rgb24, full.data(), full.size(), w * 3).status,
              DecodeStatus::Ok);
    for (const Rect roi : {Rect{203, 117, 150, 90}, Rect{0, 0, 64, 20}, Rect{500, 400, 140, 80},
                           Rect{16, 33, 600, 1}}) {
      std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
      const auto r = d.decodeRegion(jpg, roi, PixelFormat::Rgb24, out.data(), out.size(), w * 3);
      ASSERT_EQ(r.status, DecodeStatus::Ok) << d.lastError();
      EXPECT_TRUE(r.restartCut);
      EXPECT_EQ(r.region.y, roi.y);
      EXPECT_EQ(r.region.height, std::min(roi.height, h - roi.y));
      EXPECT_LE(r.region.x, roi.x);
      const double diff = meanAbsDiff(
          out.data(), w * 3, &full[(static_cast<std::size_t>(r.region.y) * w + r.region.x) * 3],
          w * 3, r.width, r.height, 3);
      EXPECT_LT(diff, 0.5) << roi.x << "," << roi.y;
    }
  }
  // Without restart markers the region is still right, through the skip path.
  const auto plain = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 90);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
  const auto r = d.decodeRegion(plain, Rect{100, 100, 50, 50}, PixelFormat::Rgb24, out.data(),
                                out.size(), w * 3);
  ASSERT_EQ(r.status, DecodeStatus::Ok);
  EXPECT_FALSE(r.restartCut);
}

TEST(Jpeg, BadDataAndSmallBuffersAreReportedNotCrashed) {
  const int w = 64, h = 48;
  const auto rgb = pattern(w, h);
  const auto jpg = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 90);
  Decoder d;
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
  EXPECT_EQ(d.decode(jpg, PixelFormat::Rgb24, out.data(), out.size() - 1, w * 3).status,
            DecodeStatus::BufferTooSmall);
  const std::vector<std::uint8_t> junk(500, 0x5A);
  EXPECT_EQ(d.decode(junk, PixelFormat::Rgb24, out.data(), out.size(), w * 3).status,
            DecodeStatus::BadData);
  EXPECT_NE(std::string(d.lastError()), "");
  EXPECT_EQ(d.decode({}, PixelFormat::Rgb24, out.data(), out.size(), w * 3).status,
            DecodeStatus::BadData);
  // A frame cut in half still decodes (libjpeg pads it) or fails cleanly; the decoder then works.
  const std::vector<std::uint8_t> cut(jpg.begin(), jpg.begin() + static_cast<long>(jpg.size() / 2));
  const auto r = d.decode(cut, PixelFormat::Rgb24, out.data(), out.size(), w * 3);
  EXPECT_TRUE(r.status == DecodeStatus::Ok || r.status == DecodeStatus::BadData);
  EXPECT_EQ(d.decode(jpg, PixelFormat::Rgb24, out.data(), out.size(), w * 3).status,
            DecodeStatus::Ok);
}

// Decoding allocates nothing: libjpeg's per-image pool comes from the decoder's arena, counted at
// the C allocator (interposed by nasion_test_alloc; not under ASan). A 2160p 4:2:0 frame with
// restart markers, as the Kinect's widest mode: full RGB (the arena's sizing case), full gray,
// half scale, a region by the restart cut and one by the skip path; then a decoder sized for a
// narrower frame, which still decodes it through libjpeg's own manager and counts the overflow.
TEST(Jpeg, DecodingAllocatesNothingOnce2160pFramesFitTheArena) {
  if (!nasion::test::mallocCountingAvailable()) GTEST_SKIP() << "ASan owns malloc here";
  const int w = 3840, h = 2160;
  const auto rgb = pattern(w, h);
  const auto marked = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 85, 1);
  const auto plain = encode(rgb.data(), w, h, w * 3, PixelFormat::Rgb24, 85);
  Decoder d(w);
  d.reserve(plain.size());
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w) * h * 3);
  const auto all = [&] {
    int ok = 0;
    ok += d.decode(marked, PixelFormat::Rgb24, out.data(), out.size(), w * 3).status ==
          DecodeStatus::Ok;
    ok += d.decode(plain, PixelFormat::Gray8, out.data(), out.size(), w).status == DecodeStatus::Ok;
    ok += d.decodeScaled(marked, 2, PixelFormat::Gray8, out.data(), out.size(), w / 2).status ==
          DecodeStatus::Ok;
    const auto r = d.decodeRegion(marked, Rect{1700, 900, 400, 400}, PixelFormat::Gray8, out.data(),
                                  out.size(), 432);
    ok += r.status == DecodeStatus::Ok && r.restartCut;
    const auto q = d.decodeRegion(plain, Rect{1700, 900, 400, 400}, PixelFormat::Gray8, out.data(),
                                  out.size(), 432);
    ok += q.status == DecodeStatus::Ok && !q.restartCut;
    ImageInfo info;
    ok += d.info(plain, info);
    return ok;
  };
  ASSERT_EQ(all(), 6);  // the first frame also makes libjpeg's permanent tables, once
  nasion::test::AllocationScope scope;
  for (int round = 0; round < 3; ++round) ASSERT_EQ(all(), 6) << d.lastError();
  const nasion::test::MallocCounts c = scope.c();
  const ArenaStats a = d.arena();
  std::printf(
      "[ figure ] 2160p decodes x18: %llu malloc, %llu realloc, %llu free; arena %zu of "
      "%zu bytes used, %llu overflows\n",
      static_cast<unsigned long long>(c.malloc), static_cast<unsigned long long>(c.realloc),
      static_cast<unsigned long long>(c.free), a.highWaterBytes, a.capacityBytes,
      static_cast<unsigned long long>(a.overflows));
  EXPECT_EQ(c.allocations(), 0u);
  EXPECT_EQ(c.free, 0u);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_EQ(a.overflows, 0u);
  EXPECT_LE(a.highWaterBytes, a.capacityBytes);
  // A decoder sized for 720p takes a 2160p frame all the same, from libjpeg's own manager.
  Decoder small(1280);
  EXPECT_EQ(small.decode(marked, PixelFormat::Rgb24, out.data(), out.size(), w * 3).status,
            DecodeStatus::Ok);
  EXPECT_GT(small.arena().overflows, 0u);
}

}  // namespace
}  // namespace nasion::hal::jpeg
