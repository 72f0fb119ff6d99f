#include "nasion/hal/camera/jpeg/Jpeg.hpp"

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>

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
    case DecodeStatus::Ok: return "ok";
    case DecodeStatus::BadData: return "bad JPEG data";
    case DecodeStatus::BufferTooSmall: return "destination too small";
    case DecodeStatus::BadRequest: return "bad request";
  }
  return "?";
}

struct Decoder::State {
  jpeg_decompress_struct cinfo{};
  ErrorManager err{};
};

Decoder::Decoder() : m_state(std::make_unique<State>()) {
  State& s = *m_state;
  s.cinfo.err = jpeg_std_error(&s.err.pub);
  s.err.pub.error_exit = onError;
  s.err.pub.emit_message = onMessage;
  s.err.message = m_error;
  jpeg_create_decompress(&s.cinfo);
}

Decoder::~Decoder() { jpeg_destroy_decompress(&m_state->cinfo); }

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
      static_cast<std::size_t>(strideBytes) * static_cast<std::size_t>(rows - 1) + rowBytes > dstBytes) {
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
  r.region = {static_cast<int>(x) * denominator, y0 * denominator, static_cast<int>(w) * denominator,
              rows * denominator};
  jpeg_abort_decompress(&c);  // rows below the region are never decoded
  r.status = DecodeStatus::Ok;
  return r;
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
    return {DecodeStatus::BadRequest, 0, 0, {}};
  }
  return run(*m_state, jpeg, denominator, nullptr, format, dst, dstBytes, strideBytes);
}

DecodeResult Decoder::decodeRegion(std::span<const std::uint8_t> jpeg, Rect roi,
                                   PixelFormat format, std::uint8_t* dst, std::size_t dstBytes,
                                   int strideBytes) noexcept {
  if (roi.width <= 0 || roi.height <= 0) return {DecodeStatus::BadRequest, 0, 0, {}};
  return run(*m_state, jpeg, 1, &roi, format, dst, dstBytes, strideBytes);
}

std::vector<std::uint8_t> encode(const std::uint8_t* pixels, int width, int height, int strideBytes,
                                 PixelFormat format, int quality) {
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
