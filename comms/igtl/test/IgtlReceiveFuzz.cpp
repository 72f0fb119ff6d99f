// The server's receive path: arbitrary bytes from a client, cut into chunks whose sizes the
// input's first byte chooses (a message may arrive a byte at a time).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "nasion/comms/igtl/IgtlWire.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 64;
  nasion::comms::IgtlReceiver rx;
  std::uint64_t messages = 0;
  for (std::size_t i = 1; i < size; i += chunk) {
    const std::size_t n = size - i < chunk ? size - i : chunk;
    if (!rx.feed({data + i, n}, [&](const nasion::comms::IgtlReceived& m) {
          if (m.bodyBytes > nasion::comms::IgtlReceiver::kMaxBodyBytes) std::abort();
          ++messages;
        })) {
      if (rx.error()[0] == '\0') std::abort();  // an error always says what
      break;
    }
  }
  if (rx.messages() != messages) std::abort();
  return 0;
}
