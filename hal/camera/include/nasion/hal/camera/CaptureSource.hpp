// The interface the pipeline reads one device through. Backends: recorded (playback of an Azure
// Kinect recording, a clinic's or a synthetic session from sim/) and k4a (a live device, when the
// SDK is present). The synthetic world writes recordings rather than serving captures, so that what
// the tests replay goes through the same reader as a clinic's files.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <string>

#include "nasion/hal/camera/Camera.hpp"
#include "nasion/hal/camera/FramePool.hpp"

namespace nasion::hal {

enum class ReadStatus : std::uint8_t {
  Ok,             // `out` holds a capture
  EndOfStream,    // no more captures (the recording ended)
  PoolExhausted,  // every pooled buffer is held downstream; the capture was dropped and counted
  Corrupt,        // damaged data was skipped and counted; call again
  NotReady,       // nothing yet (a live read timed out, or the device is away and being
                  // reopened: see health()); call again
  Failed,         // unrecoverable (I/O error); see lastError()
};

const char* toString(ReadStatus s) noexcept;

// The cables in a device's sync jacks (k4a_device_get_sync_jack), where the source can tell.
struct SyncJacks {
  bool known = false;  // false: a recording, which does not say
  bool in = false;     // a cable in Sync In (a subordinate's, from the master or a generator)
  bool out = false;    // a cable in Sync Out (a master's, to the subordinate)
};

// A live device as the camera library lists it (`nasion devices`). One open in another process
// cannot be read: `openable` false, and nothing else known.
struct AttachedDevice {
  std::uint32_t index = 0;  // the library's device index
  bool openable = false;
  DeviceInfo device;
  SyncJacks syncJacks;
};

// What a source knows about its device.
struct SourceInfo {
  DeviceConfig config;
  DeviceInfo device;
  std::string calibrationJson;  // the device's factory calibration (empty if unknown)
  SyncJacks syncJacks;          // as read at open
};

// Whether the device is there now. A recording always is; a live device lost (unplugged, or its
// reads failing) is not, until it is found again and restarted. Read from any thread.
struct SourceHealth {
  bool connected = true;
  std::uint64_t losses = 0;       // times the device was lost
  std::uint64_t reopens = 0;      // times it was found again and restarted
  std::uint64_t timeouts = 0;     // reads that timed out with the device there
  std::int64_t lostAtNs = 0;      // CLOCK_MONOTONIC of the last loss (0: never)
  std::int64_t reopenedAtNs = 0;  // CLOCK_MONOTONIC of the last reopen (0: never)
  float temperatureC = NAN;       // the device's, at its last capture (NAN: unknown)
  // The cables as read at the last open or reopen (a cable moved while the device was away shows
  // here, not in info()); known false: the source cannot tell, info().syncJacks holds.
  SyncJacks syncJacks;
};

// Failure counters; each shows up in DeviceStatus.
struct SourceCounters {
  std::uint64_t captures = 0;
  std::uint64_t dropped = 0;             // captures lost (pool exhausted, device drops)
  std::uint64_t corruptBlocks = 0;       // blocks skipped as damaged
  std::uint64_t incompleteCaptures = 0;  // captures missing an enabled image
  std::uint64_t timestampBackwards = 0;  // a capture older than the one before
  std::uint64_t timestampGaps = 0;       // frames missing according to the timestamps
};

// A timed event a device or recording carries beside captures: an IMU sample or a block of a
// custom track (e.g. TMS trigger edges).
struct DataEvent {
  static constexpr std::size_t kMaxPayload = 64;
  std::int32_t track = -1;  // kImuTrack, or the index of a custom track of the source
  std::int64_t deviceTimestampUs = 0;
  std::uint8_t size = 0;
  std::uint8_t payload[kMaxPayload] = {};
};
inline constexpr std::int32_t kImuTrack = -2;

class CaptureSource {
 public:
  virtual ~CaptureSource() = default;
  virtual const SourceInfo& info() const noexcept = 0;
  // The next capture, in buffers of the source's pool. No heap allocation.
  virtual ReadStatus next(PooledCapture& out) noexcept = 0;
  // Data events read so far and not yet drained, oldest first. No heap allocation.
  virtual std::size_t drainEvents(std::span<DataEvent> out) noexcept = 0;
  virtual SourceCounters counters() const noexcept = 0;
  virtual std::string lastError() const = 0;
  // Back to the first capture, for a looping replay (the sequence numbers go on). false: this
  // source cannot (a live device). No heap allocation.
  virtual bool rewind() noexcept { return false; }
  // Whether the device is there (thread-safe; no heap allocation).
  virtual SourceHealth health() const noexcept { return {}; }
};

}  // namespace nasion::hal
