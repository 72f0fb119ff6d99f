// MJPEG decode with libjpeg-turbo (its libjpeg API, which has the crop and skip calls the
// TurboJPEG 2.1 API lacks), into caller-owned (pooled) buffers. Three ways: the full frame; a
// frame scaled by DCT scaling (1/2, 1/4, 1/8); and a region of interest.
//
// Region of interest: jpeg_crop_scanline limits IDCT and colour conversion to the columns,
// jpeg_skip_scanlines skips them for the rows above, rows below are never decoded. Entropy
// decoding of every row above the region still has to run, which bounds the gain (about 2.3x on
// a 2160p frame). When the frame carries restart markers at MCU-row boundaries (DRI), the decoder
// instead cuts the entropy-coded data at the markers and decodes only the MCU rows the region
// needs (about 8x); DecodeResult::restartCut says which path was taken.
// One decoder per thread; reusing it reuses libjpeg's state and the cut buffer.
//
// Memory: libjpeg's per-image pool (JPOOL_IMAGE: the coefficient, main, upsampling and colour
// conversion buffers, the Huffman tables, the master decompressor) is created and freed for
// every image. The decoder gives libjpeg its own memory manager methods (the `cinfo->mem`
// function pointers the library calls for every pool allocation) that serve that pool from one
// arena allocated at construction, reset when libjpeg frees the pool: a baseline frame up to the
// arena's width decodes with no call to malloc (`unit.hal.jpeg` counts them). A request the
// arena cannot hold (a wider or progressive frame: its whole-image coefficient arrays) goes to
// libjpeg's own manager and is counted in `arena().overflows`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nasion::hal::jpeg {

enum class PixelFormat : std::uint8_t { Gray8, Rgb24 };

inline int bytesPerPixel(PixelFormat f) noexcept {
  return f == PixelFormat::Gray8 ? 1 : 3;
}

struct Rect {
  int x = 0, y = 0, width = 0, height = 0;
};

enum class DecodeStatus : std::uint8_t { Ok, BadData, BufferTooSmall, BadRequest };
const char* toString(DecodeStatus s) noexcept;

struct DecodeResult {
  DecodeStatus status = DecodeStatus::BadData;
  int width = 0;  // of the decoded image
  int height = 0;
  Rect region;              // the part of the source frame (full-resolution pixels) it covers
  bool restartCut = false;  // decodeRegion decoded only the needed MCU rows (restart markers)
};

struct ImageInfo {
  int width = 0;
  int height = 0;
  int components = 0;
};

// The image-pool arena's figures.
struct ArenaStats {
  std::size_t capacityBytes = 0;
  std::size_t highWaterBytes = 0;  // the most one image has used
  std::uint64_t overflows = 0;     // requests served by libjpeg's own (malloc) manager
};

class Decoder {
 public:
  // The widest frame (px) to decode without an allocation; 3840 is the Kinect's widest mode.
  explicit Decoder(int maxWidth = 3840);
  ~Decoder();
  Decoder(const Decoder&) = delete;
  Decoder& operator=(const Decoder&) = delete;

  // Reads the header only.
  bool info(std::span<const std::uint8_t> jpeg, ImageInfo& out) noexcept;

  // Full frame. dst holds height rows of strideBytes.
  DecodeResult decode(std::span<const std::uint8_t> jpeg, PixelFormat format, std::uint8_t* dst,
                      std::size_t dstBytes, int strideBytes) noexcept;
  // Scaled by 1/denominator, denominator in {1, 2, 4, 8}.
  DecodeResult decodeScaled(std::span<const std::uint8_t> jpeg, int denominator, PixelFormat format,
                            std::uint8_t* dst, std::size_t dstBytes, int strideBytes) noexcept;
  // A region of interest at full resolution. The region is widened on the left to the JPEG's
  // iMCU boundary (8 or 16 px) as libjpeg requires; the result's `region` says what was decoded.
  // Rows are written from dst with strideBytes; the region is clipped to the image.
  DecodeResult decodeRegion(std::span<const std::uint8_t> jpeg, Rect roi, PixelFormat format,
                            std::uint8_t* dst, std::size_t dstBytes, int strideBytes) noexcept;

  const char* lastError() const noexcept { return m_error; }
  ArenaStats arena() const noexcept;
  // Sizes the restart-marker path's buffer for JPEGs up to `jpegBytes` (it grows, once, past it).
  void reserve(std::size_t jpegBytes);
  // The arena that decodes any baseline frame up to maxWidth px wide (see Jpeg.cpp).
  static std::size_t arenaBytesFor(int maxWidth) noexcept;

  struct State;

 private:
  std::unique_ptr<State> m_state;
  char m_error[200] = {};
};

// Encodes 8-bit gray or RGB rows into a baseline JPEG (4:2:0 for RGB, as a Kinect's MJPEG),
// with a restart marker every `restartRows` MCU rows (0: none). For tests, the synthetic
// generator and the recorder; allocates.
std::vector<std::uint8_t> encode(const std::uint8_t* pixels, int width, int height, int strideBytes,
                                 PixelFormat format, int quality, int restartRows = 0);

}  // namespace nasion::hal::jpeg
