// The interface the pipeline reads one device through. Backends: recorded (playback of an Azure
// Kinect recording, a clinic's or a synthetic session from sim/) and k4a (a live device, when the
// SDK is present). The synthetic world writes recordings rather than serving captures, so that what
// the tests replay goes through the same reader as a clinic's files.
#pragma once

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
  Failed,         // unrecoverable (I/O error, device lost); see lastError()
};

const char* toString(ReadStatus s) noexcept;

// What a source knows about its device.
struct SourceInfo {
  DeviceConfig config;
  DeviceInfo device;
  std::string calibrationJson;  // the device's factory calibration (empty if unknown)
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
};

}  // namespace nasion::hal
