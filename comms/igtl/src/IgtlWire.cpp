#include "nasion/comms/igtl/IgtlWire.hpp"

#include <igtl_header.h>
#include <igtl_transform.h>
#include <igtl_util.h>

#include <cstdio>
#include <cstring>

namespace nasion::comms {

namespace {

void putU16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void putU64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (56 - 8 * i));
}
std::uint64_t getU64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}

// The header in front of `bodyBytes` bytes of body, in network byte order, with the body's CRC.
void writeHeader(const char* type, const char* device, std::int64_t wallNs, std::uint8_t* msg,
                 std::size_t bodyBytes) noexcept {
  igtl_header h{};
  h.version = 1;  // protocol 2 messages carry header version 1
  std::memcpy(h.name, type, ::strnlen(type, IGTL_HEADER_TYPE_SIZE));  // NUL-padded, not ended
  std::memcpy(h.device_name, device, ::strnlen(device, IGTL_HEADER_NAME_SIZE));
  h.timestamp = igtlTimestamp(wallNs);
  h.body_size = bodyBytes;
  h.crc = crc64(msg + kIgtlHeaderBytes, bodyBytes, 0);
  igtl_header_convert_byte_order(&h);
  static_assert(sizeof h == kIgtlHeaderBytes);
  std::memcpy(msg, &h, sizeof h);
}

}  // namespace

std::uint64_t igtlTimestamp(std::int64_t wallNs) noexcept {
  if (wallNs < 0) wallNs = 0;
  const auto sec = static_cast<std::uint64_t>(wallNs / 1'000'000'000);
  const auto ns = static_cast<igtl_uint32>(wallNs % 1'000'000'000);
  return (sec << 32) | igtl_nanosec_to_frac(ns);
}

std::int64_t igtlTimestampNs(std::uint64_t stamp) noexcept {
  const auto sec = static_cast<std::int64_t>(stamp >> 32);
  const auto frac = static_cast<igtl_uint32>(stamp & 0xffffffffu);
  return sec * 1'000'000'000 + static_cast<std::int64_t>(igtl_frac_to_nanosec(frac));
}

void encodeTransform(const char* device, const core::Se3& a_T_b, std::int64_t wallNs,
                     std::span<std::uint8_t, kIgtlTransformBytes> out) noexcept {
  // The body is the upper 3x4 of the matrix, column by column: the rotation's columns (the
  // protocol's normals), then the translation (igtl_transform.h).
  const core::Mat3 r = a_T_b.rotationMatrix();
  const core::Vec3& t = a_T_b.translation();
  igtl_float32 body[12];
  for (int c = 0; c < 3; ++c) {
    for (int row = 0; row < 3; ++row) body[c * 3 + row] = static_cast<igtl_float32>(r(row, c));
    body[9 + c] = static_cast<igtl_float32>(t[c]);
  }
  igtl_transform_convert_byte_order(body);
  std::memcpy(out.data() + kIgtlHeaderBytes, body, sizeof body);
  writeHeader("TRANSFORM", device, wallNs, out.data(), sizeof body);
}

std::size_t encodeStatus(const char* device, IgtlStatusCode code, std::int64_t subcode,
                         const char* errorName, const char* text, std::int64_t wallNs,
                         std::span<std::uint8_t, kIgtlStatusMaxBytes> out) noexcept {
  // Body: code (u16), subcode (i64), error name (20 bytes), the text with its NUL.
  std::uint8_t* b = out.data() + kIgtlHeaderBytes;
  putU16(b, static_cast<std::uint16_t>(code));
  putU64(b + 2, static_cast<std::uint64_t>(subcode));
  std::memset(b + 10, 0, kIgtlNameBytes);
  std::memcpy(b + 10, errorName, ::strnlen(errorName, kIgtlNameBytes));
  const std::size_t len = std::min(std::strlen(text), kIgtlStatusTextMax);
  std::memcpy(b + 30, text, len);
  b[30 + len] = 0;
  const std::size_t bodyBytes = 30 + len + 1;
  writeHeader("STATUS", device, wallNs, out.data(), bodyBytes);
  return kIgtlHeaderBytes + bodyBytes;
}

bool IgtlReceiver::parseHeader() noexcept {
  const std::uint64_t at = m_offset - kIgtlHeaderBytes;
  const unsigned version = (static_cast<unsigned>(m_header[0]) << 8) | m_header[1];
  if (version != 1 && version != 2) {
    std::snprintf(m_error, sizeof m_error, "header at byte %llu: version %u is not 1 or 2",
                  static_cast<unsigned long long>(at), version);
    return false;
  }
  for (std::size_t k = 0; k < 12; ++k) {
    const std::uint8_t ch = m_header[2 + k];
    if (ch != 0 && (ch < 0x20 || ch > 0x7e)) {
      std::snprintf(m_error, sizeof m_error,
                    "header at byte %llu: type name byte %zu is 0x%02x, not printable",
                    static_cast<unsigned long long>(at), k, ch);
      return false;
    }
  }
  std::memcpy(m_current.type, m_header + 2, 12);
  m_current.type[12] = 0;
  std::memcpy(m_current.device, m_header + 14, 20);
  m_current.device[20] = 0;
  m_current.bodyBytes = getU64(m_header + 42);
  if (m_current.bodyBytes > kMaxBodyBytes) {
    std::snprintf(
        m_error, sizeof m_error, "header at byte %llu: body size %llu is over the %llu-byte limit",
        static_cast<unsigned long long>(at), static_cast<unsigned long long>(m_current.bodyBytes),
        static_cast<unsigned long long>(kMaxBodyBytes));
    return false;
  }
  m_bodyLeft = m_current.bodyBytes;
  return true;
}

}  // namespace nasion::comms
