// libFuzzer target: Azure Kinect recordings are outside data. Each input is served from a memfd
// and played through the reader and the playback source.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "nasion/hal/camera/mkv/MkvReader.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nasion::hal;  // NOLINT(google-build-using-namespace)
  static const int fd = memfd_create("nasion-fuzz.mkv", 0);
  if (fd < 0) std::abort();
  if (ftruncate(fd, 0) != 0 || pwrite(fd, data, size, 0) != static_cast<ssize_t>(size))
    std::abort();
  const std::string path = "/proc/self/fd/" + std::to_string(fd);

  if (auto reader = mkv::MkvReader::open(path); reader.ok()) {
    std::vector<std::uint8_t> frame(1 << 16);
    mkv::BlockRef b;
    for (int i = 0; i < 2000; ++i) {
      const auto st = (*reader)->nextBlock(b);
      if (st == mkv::BlockStatus::End || st == mkv::BlockStatus::Truncated) break;
      if (st == mkv::BlockStatus::Ok && b.frameCount > 0) {
        (void)(*reader)->readFrame(b, b.frameCount - 1, frame.data(), frame.size());
      }
    }
  }
  if (auto src = RecordedSource::open(
          path, {.poolDepth = 2, .eventCapacity = 16, .requireCalibration = false});
      src.ok()) {
    PooledCapture pc;
    DataEvent events[8];
    for (int i = 0; i < 200 && (*src)->next(pc) != ReadStatus::EndOfStream; ++i) {
      (*src)->drainEvents(events);
      pc.frame.reset();
    }
  }
  return 0;
}
