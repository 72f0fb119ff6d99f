#include "nasion/hal/camera/jpeg/Jpeg.hpp"

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

// jpeglib.h needs size_t and FILE declared first.
#include <jpeglib.h>

namespace nasion::hal::jpeg {

namespace {

struct ErrorManager {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char* message;
};

constexpr JDIMENSION kMaxSide = 8192;
constexpr std::size_t kArenaBytesPerPixelOfWidth = 40;  // see Decoder::arenaBytesFor

[[noreturn]] void onError(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<ErrorManager*>(cinfo->err);
  char buf[JMSG_LENGTH_MAX];
  (*cinfo->err->format_message)(cinfo, buf);
  std::snprintf(err->message, 200, "%s", buf);
  std::longjmp(err->jump, 1);
}

void onMessage(j_common_ptr, int) {}  // corrupt-data warnings: the decode result tells

}  // namespace

const char* toString(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::Ok:
      return "ok";
    case DecodeStatus::BadData:
      return "bad JPEG data";
    case DecodeStatus::BufferTooSmall:
      return "destination too small";
    case DecodeStatus::BadRequest:
      return "bad request";
  }
  return "?";
}

namespace {

// Every block of the arena starts on 64 bytes, and a sample row's length is a multiple of 64:
// libjpeg-turbo's SIMD routines need 32-byte aligned rows and may write up to 2 * ALIGN_SIZE
// (64) samples past a row's end, which its own alloc_sarray pads for (jmemmgr.c, ALIGN_SIZE).
constexpr std::size_t kAlign = 64;

constexpr std::size_t alignUp(std::size_t n, std::size_t a) noexcept {
  return (n + a - 1) / a * a;
}

// The memory manager methods the decoder replaces (jpeglib.h, struct jpeg_memory_mgr), kept to
// serve what the arena does not: the permanent pool (the source and marker managers, the
// quantisation and Huffman tables: allocated once, on the first frame) and any overflow.
struct LibjpegMethods {
  void* (*allocSmall)(j_common_ptr, int, size_t) = nullptr;
  void* (*allocLarge)(j_common_ptr, int, size_t) = nullptr;
  JSAMPARRAY (*allocSarray)(j_common_ptr, int, JDIMENSION, JDIMENSION) = nullptr;
  JBLOCKARRAY (*allocBarray)(j_common_ptr, int, JDIMENSION, JDIMENSION) = nullptr;
  void (*freePool)(j_common_ptr, int) = nullptr;
};

// JPOOL_IMAGE served from one block: a bump allocator, reset when libjpeg frees the pool
// (jpeg_abort_decompress after every image, and on every error).
struct Arena {
  std::unique_ptr<std::uint8_t[]> storage;
  std::uint8_t* base = nullptr;
  std::size_t capacity = 0, used = 0, highWater = 0;
  std::uint64_t overflows = 0;

  void* take(std::size_t n) noexcept {
    const std::size_t at = alignUp(used, kAlign);
    if (n > capacity || at > capacity - n) return nullptr;
    used = at + n;
    highWater = std::max(highWater, used);
    return base + at;
  }
};

}  // namespace

struct Decoder::State {
  jpeg_decompress_struct cinfo{};
  ErrorManager err{};
  std::vector<std::uint8_t> cut;  // the reduced JPEG of the restart-marker path; see reserve()
  Arena arena;
  LibjpegMethods libjpeg;
};

namespace {

Decoder::State& stateOf(j_common_ptr c) noexcept {
  return *static_cast<Decoder::State*>(c->client_data);
}

void* allocSmall(j_common_ptr c, int pool, size_t n) {
  Decoder::State& s = stateOf(c);
  if (pool == JPOOL_IMAGE) {
    if (void* p = s.arena.take(n)) return p;
    ++s.arena.overflows;
  }
  return s.libjpeg.allocSmall(c, pool, n);
}

void* allocLarge(j_common_ptr c, int pool, size_t n) {
  Decoder::State& s = stateOf(c);
  if (pool == JPOOL_IMAGE) {
    if (void* p = s.arena.take(n)) return p;
    ++s.arena.overflows;
  }
  return s.libjpeg.allocLarge(c, pool, n);
}

// A 2-D array as libjpeg's alloc_sarray/alloc_barray make it: the row pointers, then the rows,
// each `rowBytes` apart. nullptr (and the arena as it was) when it does not fit.
template <class Row>
Row* takeArray(Arena& a, std::size_t rowBytes, JDIMENSION rows) noexcept {
  const std::size_t mark = a.used;
  auto* pointers = static_cast<Row*>(a.take(sizeof(Row) * rows));
  auto* data = static_cast<std::uint8_t*>(
      pointers != nullptr && rowBytes <= a.capacity / std::max<JDIMENSION>(rows, 1)
          ? a.take(rowBytes * rows)
          : nullptr);
  if (data == nullptr) {
    a.used = mark;
    return nullptr;
  }
  for (JDIMENSION r = 0; r < rows; ++r) pointers[r] = reinterpret_cast<Row>(data + rowBytes * r);
  return pointers;
}

JSAMPARRAY allocSarray(j_common_ptr c, int pool, JDIMENSION samplesPerRow, JDIMENSION rows) {
  Decoder::State& s = stateOf(c);
  if (pool == JPOOL_IMAGE) {
    const std::size_t rowBytes = alignUp(std::size_t{samplesPerRow} * sizeof(JSAMPLE), kAlign);
    if (JSAMPARRAY p = takeArray<JSAMPROW>(s.arena, rowBytes, rows)) return p;
    ++s.arena.overflows;
  }
  return s.libjpeg.allocSarray(c, pool, samplesPerRow, rows);
}

JBLOCKARRAY allocBarray(j_common_ptr c, int pool, JDIMENSION blocksPerRow, JDIMENSION rows) {
  Decoder::State& s = stateOf(c);
  if (pool == JPOOL_IMAGE) {
    const std::size_t rowBytes = alignUp(std::size_t{blocksPerRow} * sizeof(JBLOCK), kAlign);
    if (JBLOCKARRAY p = takeArray<JBLOCKROW>(s.arena, rowBytes, rows)) return p;
    ++s.arena.overflows;
  }
  return s.libjpeg.allocBarray(c, pool, blocksPerRow, rows);
}

void freePool(j_common_ptr c, int pool) {
  Decoder::State& s = stateOf(c);
  if (pool == JPOOL_IMAGE) s.arena.used = 0;
  s.libjpeg.freePool(c, pool);  // what overflowed, and the virtual arrays' backing store
}

}  // namespace

std::size_t Decoder::arenaBytesFor(int maxWidth) noexcept {
  // What one image's pool holds grows with the width: the main controller's context rows and the
  // upsampling and colour conversion rows of three components, all rows as wide as the image.
  // A full-size RGB decode of a 4:2:0 frame is the most demanding the decoder does: at 3840 px
  // its pool peaks at 143 KB, 37 bytes per pixel of width (`unit.hal.jpeg` prints the figure and
  // checks that 2160p frames, full, scaled and by region, fit). 40 per pixel plus 64 KiB leaves
  // a margin for the fixed part (master, Huffman tables, the MCU buffer).
  const std::size_t w = alignUp(static_cast<std::size_t>(std::max(maxWidth, 16)), 16);
  return alignUp(std::size_t{64} * 1024 + w * kArenaBytesPerPixelOfWidth, 4096);
}

Decoder::Decoder(int maxWidth) : m_state(std::make_unique<State>()) {
  State& s = *m_state;
  s.cinfo.err = jpeg_std_error(&s.err.pub);
  s.err.pub.error_exit = onError;
  s.err.pub.emit_message = onMessage;
  s.err.message = m_error;
  jpeg_create_decompress(&s.cinfo);
  Arena& a = s.arena;
  a.capacity = arenaBytesFor(maxWidth);
  a.storage = std::make_unique<std::uint8_t[]>(a.capacity + kAlign);
  a.base = a.storage.get() + (kAlign - reinterpret_cast<std::uintptr_t>(a.storage.get()) % kAlign);
  jpeg_memory_mgr& m = *s.cinfo.mem;
  s.libjpeg = {m.alloc_small, m.alloc_large, m.alloc_sarray, m.alloc_barray, m.free_pool};
  s.cinfo.client_data = &s;
  m.alloc_small = allocSmall;
  m.alloc_large = allocLarge;
  m.alloc_sarray = allocSarray;
  m.alloc_barray = allocBarray;
  m.free_pool = freePool;
}

Decoder::~Decoder() {
  jpeg_destroy_decompress(&m_state->cinfo);
}

ArenaStats Decoder::arena() const noexcept {
  const Arena& a = m_state->arena;
  return {a.capacity, a.highWater, a.overflows};
}

void Decoder::reserve(std::size_t jpegBytes) {
  m_state->cut.reserve(jpegBytes + jpegBytes / 4);
}

namespace {

// Runs one decode. setjmp lives in this frame; every libjpeg call that can fail is inside it.
// mode: 0 full/scaled, 1 region.
DecodeResult run(Decoder::State& s, std::span<const std::uint8_t> jpeg, int denominator,
                 const Rect* roi, PixelFormat format, std::uint8_t* dst, std::size_t dstBytes,
                 int strideBytes) {
  jpeg_decompress_struct& c = s.cinfo;
  DecodeResult r;
  if (jpeg.empty() || jpeg.size() > 0xFFFFFFFFu) {
    r.status = DecodeStatus::BadData;
    return r;
  }
  if (setjmp(s.err.jump)) {
    jpeg_abort_decompress(&c);
    r.status = DecodeStatus::BadData;
    return r;
  }
  jpeg_mem_src(&c, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  if (jpeg_read_header(&c, TRUE) != JPEG_HEADER_OK) {
    jpeg_abort_decompress(&c);
    return r;
  }
  if (c.image_width > kMaxSide || c.image_height > kMaxSide) {  // no Kinect mode is larger
    jpeg_abort_decompress(&c);
    return r;
  }
  c.out_color_space = format == PixelFormat::Gray8 ? JCS_GRAYSCALE : JCS_RGB;
  c.scale_num = 1;
  c.scale_denom = static_cast<unsigned>(denominator);
  c.dct_method = JDCT_ISLOW;
  jpeg_start_decompress(&c);
  const int bpp = bytesPerPixel(format);
  JDIMENSION x = 0, w = c.output_width;
  int y0 = 0;
  int rows = static_cast<int>(c.output_height);
  if (roi != nullptr) {
    const int rx = std::max(0, roi->x);
    const int ry = std::max(0, roi->y);
    const int rx1 = std::min(static_cast<int>(c.output_width), roi->x + roi->width);
    const int ry1 = std::min(static_cast<int>(c.output_height), roi->y + roi->height);
    if (rx1 <= rx || ry1 <= ry) {
      jpeg_abort_decompress(&c);
      r.status = DecodeStatus::BadRequest;
      return r;
    }
    x = static_cast<JDIMENSION>(rx);
    w = static_cast<JDIMENSION>(rx1 - rx);
    jpeg_crop_scanline(&c, &x, &w);  // widens to the iMCU boundary
    y0 = ry;
    rows = ry1 - ry;
  }
  const std::size_t rowBytes = static_cast<std::size_t>(w) * static_cast<std::size_t>(bpp);
  if (strideBytes < static_cast<int>(rowBytes) ||
      static_cast<std::size_t>(strideBytes) * static_cast<std::size_t>(rows - 1) + rowBytes >
          dstBytes) {
    jpeg_abort_decompress(&c);
    r.status = DecodeStatus::BufferTooSmall;
    return r;
  }
  if (y0 > 0) jpeg_skip_scanlines(&c, static_cast<JDIMENSION>(y0));
  for (int row = 0; row < rows;) {
    JSAMPROW line = dst + static_cast<std::size_t>(row) * static_cast<std::size_t>(strideBytes);
    const JDIMENSION got = jpeg_read_scanlines(&c, &line, 1);
    if (got == 0) break;
    row += static_cast<int>(got);
  }
  r.width = static_cast<int>(w);
  r.height = rows;
  r.region = {static_cast<int>(x) * denominator, y0 * denominator,
              static_cast<int>(w) * denominator, rows * denominator};
  jpeg_abort_decompress(&c);  // rows below the region are never decoded
  r.status = DecodeStatus::Ok;
  return r;
}

}  // namespace

namespace {

// The parts of a baseline JPEG the restart-marker cut needs.
struct Layout {
  std::size_t sofHeightAt = 0;  // offset of the 16-bit height in SOF0/SOF1
  int width = 0, height = 0;
  int mcuWidth = 8, mcuHeight = 8;
  unsigned restartInterval = 0;  // MCUs per restart interval (DRI)
  std::size_t scanStart = 0;     // first byte of entropy-coded data
};

bool parseLayout(std::span<const std::uint8_t> j, Layout& out) noexcept {
  if (j.size() < 4 || j[0] != 0xFF || j[1] != 0xD8) return false;
  std::size_t p = 2;
  bool haveSof = false;
  while (p + 4 <= j.size()) {
    if (j[p] != 0xFF) return false;
    const std::uint8_t m = j[p + 1];
    if (m == 0xFF) {  // fill byte
      ++p;
      continue;
    }
    const std::size_t len = static_cast<std::size_t>(j[p + 2]) << 8 | j[p + 3];
    if (len < 2 || p + 2 + len > j.size()) return false;
    const std::uint8_t* seg = &j[p + 4];
    if (m == 0xC0 || m == 0xC1) {  // baseline / extended sequential, Huffman
      if (len < 8) return false;
      out.sofHeightAt = p + 5;
      out.height = seg[1] << 8 | seg[2];
      out.width = seg[3] << 8 | seg[4];
      const int n = seg[5];
      if (n < 1 || len < 8 + 3 * static_cast<std::size_t>(n)) return false;
      int hMax = 1, vMax = 1;
      for (int c = 0; c < n; ++c) {
        hMax = std::max(hMax, seg[6 + 3 * c + 1] >> 4);
        vMax = std::max(vMax, seg[6 + 3 * c + 1] & 15);
      }
      out.mcuWidth = 8 * hMax;
      out.mcuHeight = 8 * vMax;
      haveSof = true;
    } else if ((m >= 0xC2 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC)) {
      return false;  // progressive, lossless or arithmetic: not cut
    } else if (m == 0xDD && len == 4) {
      out.restartInterval = static_cast<unsigned>(seg[0] << 8 | seg[1]);
    } else if (m == 0xDA) {
      out.scanStart = p + 2 + len;
      return haveSof && out.width > 0 && out.height > 0;
    }
    p += 2 + len;
  }
  return false;
}

// Builds in `cut` a JPEG holding MCU rows [r0, r1] of `j`, whose restart intervals start on MCU
// row boundaries. Returns false when the frame does not allow it.
bool cutRows(std::span<const std::uint8_t> j, const Layout& L, int r0, int r1,
             std::vector<std::uint8_t>& cut) noexcept {
  const int mcusPerRow = (L.width + L.mcuWidth - 1) / L.mcuWidth;
  const unsigned ri = L.restartInterval;
  if (ri == 0 || ri % static_cast<unsigned>(mcusPerRow) != 0) return false;
  const int rowsPerInterval = static_cast<int>(ri / static_cast<unsigned>(mcusPerRow));
  const int k0 = r0 / rowsPerInterval;
  const int k1 = r1 / rowsPerInterval;
  const int mcuRows = (L.height + L.mcuHeight - 1) / L.mcuHeight;
  // Find the byte range of intervals k0..k1: interval k starts after the k-th RST marker.
  std::size_t begin = 0, end = 0;
  int interval = 0;
  std::size_t p = L.scanStart;
  if (k0 == 0) begin = p;
  while (p + 1 < j.size()) {
    const auto* ff = static_cast<const std::uint8_t*>(std::memchr(&j[p], 0xFF, j.size() - p - 1));
    if (ff == nullptr) return false;
    p = static_cast<std::size_t>(ff - j.data());
    const std::uint8_t m = j[p + 1];
    if (m >= 0xD0 && m <= 0xD7) {
      ++interval;
      if (interval == k1 + 1) {
        end = p;
        break;
      }
      if (interval == k0) begin = p + 2;
      p += 2;
    } else if (m == 0xD9) {  // EOI
      end = p;
      break;
    } else {
      p += 2;  // stuffed 0xFF00 or fill: part of the data
    }
  }
  if (end == 0 || begin == 0 || end <= begin) return false;
  const int firstRow = k0 * rowsPerInterval;
  const int lastRow = std::min(mcuRows - 1, (k1 + 1) * rowsPerInterval - 1);
  const int height = std::min(L.height, (lastRow + 1) * L.mcuHeight) - firstRow * L.mcuHeight;
  const std::size_t need = L.scanStart + (end - begin) + 2;
  if (cut.size() < need) cut.resize(need + need / 4);  // grows once to the largest frame
  std::memcpy(cut.data(), j.data(), L.scanStart);
  cut[L.sofHeightAt] = static_cast<std::uint8_t>(height >> 8);
  cut[L.sofHeightAt + 1] = static_cast<std::uint8_t>(height & 0xFF);
  std::size_t o = L.scanStart;
  // Copy the intervals, renumbering RST markers from RST0.
  int rst = 0;
  std::size_t q = begin;
  while (q < end) {
    const auto* ff = static_cast<const std::uint8_t*>(std::memchr(&j[q], 0xFF, end - q));
    const std::size_t stop = ff == nullptr ? end : static_cast<std::size_t>(ff - j.data());
    std::memcpy(&cut[o], &j[q], stop - q);
    o += stop - q;
    if (stop >= end) break;
    cut[o++] = 0xFF;
    const std::uint8_t m = stop + 1 < end ? j[stop + 1] : 0x00;
    cut[o++] = (m >= 0xD0 && m <= 0xD7) ? static_cast<std::uint8_t>(0xD0 + (rst++ & 7)) : m;
    q = stop + 2;
  }
  cut[o++] = 0xFF;
  cut[o++] = 0xD9;
  cut.resize(o);
  return true;
}

}  // namespace

bool Decoder::info(std::span<const std::uint8_t> jpeg, ImageInfo& out) noexcept {
  State& s = *m_state;
  if (jpeg.empty()) return false;
  if (setjmp(s.err.jump)) {
    jpeg_abort_decompress(&s.cinfo);
    return false;
  }
  jpeg_mem_src(&s.cinfo, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  const bool ok = jpeg_read_header(&s.cinfo, TRUE) == JPEG_HEADER_OK;
  if (ok) {
    out = {static_cast<int>(s.cinfo.image_width), static_cast<int>(s.cinfo.image_height),
           s.cinfo.num_components};
  }
  jpeg_abort_decompress(&s.cinfo);
  return ok;
}

DecodeResult Decoder::decode(std::span<const std::uint8_t> jpeg, PixelFormat format,
                             std::uint8_t* dst, std::size_t dstBytes, int strideBytes) noexcept {
  return run(*m_state, jpeg, 1, nullptr, format, dst, dstBytes, strideBytes);
}

DecodeResult Decoder::decodeScaled(std::span<const std::uint8_t> jpeg, int denominator,
                                   PixelFormat format, std::uint8_t* dst, std::size_t dstBytes,
                                   int strideBytes) noexcept {
  if (denominator != 1 && denominator != 2 && denominator != 4 && denominator != 8) {
    return {DecodeStatus::BadRequest, 0, 0, {}, false};
  }
  return run(*m_state, jpeg, denominator, nullptr, format, dst, dstBytes, strideBytes);
}

DecodeResult Decoder::decodeRegion(std::span<const std::uint8_t> jpeg, Rect roi, PixelFormat format,
                                   std::uint8_t* dst, std::size_t dstBytes,
                                   int strideBytes) noexcept {
  if (roi.width <= 0 || roi.height <= 0) return {DecodeStatus::BadRequest, 0, 0, {}, false};
  Layout L;
  if (parseLayout(jpeg, L) && roi.y >= 0 && roi.y < L.height) {
    const int r0 = roi.y / L.mcuHeight;
    const int r1 = (std::min(L.height, roi.y + roi.height) - 1) / L.mcuHeight;
    std::vector<std::uint8_t>& cut = m_state->cut;
    const std::size_t keep = cut.capacity();
    if (cut.size() < keep) cut.resize(keep);  // reuse the buffer without reallocating
    if (cutRows(jpeg, L, r0, r1, cut)) {
      const int rowsPerInterval = static_cast<int>(
          L.restartInterval / static_cast<unsigned>((L.width + L.mcuWidth - 1) / L.mcuWidth));
      const int y0 = (r0 / rowsPerInterval) * rowsPerInterval * L.mcuHeight;
      Rect local = roi;
      local.y -= y0;
      DecodeResult r = run(*m_state, cut, 1, &local, format, dst, dstBytes, strideBytes);
      if (r.status == DecodeStatus::Ok) {
        r.region.y += y0;
        r.restartCut = true;
        return r;
      }
    }
  }
  return run(*m_state, jpeg, 1, &roi, format, dst, dstBytes, strideBytes);
}

std::vector<std::uint8_t> encode(const std::uint8_t* pixels, int width, int height, int strideBytes,
                                 PixelFormat format, int quality, int restartRows) {
  jpeg_compress_struct c{};
  jpeg_error_mgr err{};
  c.err = jpeg_std_error(&err);  // errors here are programming errors: libjpeg exits
  jpeg_create_compress(&c);
  unsigned char* out = nullptr;
  unsigned long outSize = 0;
  jpeg_mem_dest(&c, &out, &outSize);
  c.image_width = static_cast<JDIMENSION>(width);
  c.image_height = static_cast<JDIMENSION>(height);
  c.input_components = bytesPerPixel(format);
  c.in_color_space = format == PixelFormat::Gray8 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(&c);
  jpeg_set_quality(&c, quality, TRUE);
  c.restart_in_rows = restartRows;
  jpeg_start_compress(&c, TRUE);
  while (c.next_scanline < c.image_height) {
    auto* row = const_cast<JSAMPROW>(pixels + static_cast<std::size_t>(c.next_scanline) *
                                                  static_cast<std::size_t>(strideBytes));
    jpeg_write_scanlines(&c, &row, 1);
  }
  jpeg_finish_compress(&c);
  std::vector<std::uint8_t> bytes(out, out + outSize);
  jpeg_destroy_compress(&c);
  std::free(out);
  return bytes;
}

}  // namespace nasion::hal::jpeg
