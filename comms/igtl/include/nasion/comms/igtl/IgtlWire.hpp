// OpenIGTLink protocol 2 on the wire (openigtlink.org, "Protocol 2"; Debian libopenigtlink 1.11):
// the 58-byte header and the TRANSFORM and STATUS bodies, packed into caller buffers so that a
// pose costs no allocation (the library's igtl::MessageBase reallocates its pack whenever a body
// changes size). Byte order, the time stamp's fraction and the CRC-64 are the library's own C
// functions (igtl_header.h, igtl_transform.h, igtl_util.h). IgtlReceiver parses what a client
// sends: it validates each header before trusting a field and skips bodies it has no use for.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

#include "nasion/tracking/core/Lie.hpp"

namespace nasion::comms {

inline constexpr std::size_t kIgtlHeaderBytes = 58;
inline constexpr std::size_t kIgtlTransformBytes = kIgtlHeaderBytes + 48;
inline constexpr std::size_t kIgtlNameBytes = 20;       // device name, NUL-padded
inline constexpr std::size_t kIgtlStatusTextMax = 127;  // our STATUS strings, without the NUL
inline constexpr std::size_t kIgtlStatusMaxBytes = kIgtlHeaderBytes + 30 + kIgtlStatusTextMax + 1;

// STATUS codes of the protocol (igtl::StatusMessage's enumeration).
enum class IgtlStatusCode : std::uint16_t { Ok = 1, NotReady = 13, ShutDown = 19 };

// The header's time stamp: seconds in the upper 32 bits, a binary fraction in the lower.
std::uint64_t igtlTimestamp(std::int64_t wallNs) noexcept;
std::int64_t igtlTimestampNs(std::uint64_t stamp) noexcept;

// A TRANSFORM named `device` (at most 20 characters): a_T_b as the 3x4 matrix, translation in mm,
// stamped `wallNs` (CLOCK_REALTIME). Writes kIgtlTransformBytes into out.
void encodeTransform(const char* device, const core::Se3& a_T_b, std::int64_t wallNs,
                     std::span<std::uint8_t, kIgtlTransformBytes> out) noexcept;

// A STATUS: code, subcode, error name (at most 20 characters), text (cut at kIgtlStatusTextMax).
// Returns the bytes written into out.
std::size_t encodeStatus(const char* device, IgtlStatusCode code, std::int64_t subcode,
                         const char* errorName, const char* text, std::int64_t wallNs,
                         std::span<std::uint8_t, kIgtlStatusMaxBytes> out) noexcept;

// One message a client sent (its body skipped).
struct IgtlReceived {
  char type[13] = {};
  char device[21] = {};
  std::uint64_t bodyBytes = 0;
};

// The server's receive path for one client: a byte stream in, whole messages out. Refuses a
// header whose version is not 1 or 2, whose type is not printable ASCII, or whose body exceeds
// kMaxBodyBytes; after an error the stream is unusable (the server drops the client).
class IgtlReceiver {
 public:
  static constexpr std::uint64_t kMaxBodyBytes = 1u << 20;

  // Consumes all of `bytes`; calls onMessage(const IgtlReceived&) for each whole message.
  // Returns false on a protocol error (error() says what and at which stream offset).
  template <class F>
  bool feed(std::span<const std::uint8_t> bytes, F&& onMessage) noexcept {
    std::size_t i = 0;
    while (i < bytes.size() && m_error[0] == '\0') {
      if (m_headerFill < kIgtlHeaderBytes) {
        const std::size_t n = std::min(kIgtlHeaderBytes - m_headerFill, bytes.size() - i);
        for (std::size_t k = 0; k < n; ++k) m_header[m_headerFill + k] = bytes[i + k];
        m_headerFill += n;
        i += n;
        m_offset += n;
        if (m_headerFill == kIgtlHeaderBytes && !parseHeader()) return false;
      } else {
        const std::uint64_t n = std::min<std::uint64_t>(m_bodyLeft, bytes.size() - i);
        m_bodyLeft -= n;
        i += static_cast<std::size_t>(n);
        m_offset += n;
      }
      if (m_headerFill == kIgtlHeaderBytes && m_bodyLeft == 0) {
        onMessage(m_current);
        ++m_messages;
        m_headerFill = 0;
      }
    }
    return m_error[0] == '\0';
  }
  const char* error() const noexcept { return m_error; }
  std::uint64_t messages() const noexcept { return m_messages; }
  bool midMessage() const noexcept { return m_headerFill != 0; }
  void reset() noexcept { *this = IgtlReceiver{}; }

 private:
  bool parseHeader() noexcept;

  std::uint8_t m_header[kIgtlHeaderBytes] = {};
  std::size_t m_headerFill = 0;
  std::uint64_t m_bodyLeft = 0, m_offset = 0, m_messages = 0;
  IgtlReceived m_current;
  char m_error[96] = {};
};

}  // namespace nasion::comms
