// The recording-playback backend: serves the captures of an Azure Kinect recording through the
// CaptureSource interface, in pooled buffers, with no heap allocation per capture.
//
// Blocks are grouped into captures as the SDK's playback does: video blocks whose sync times lie
// within half a frame period belong together, where a block's sync time compensates the
// recording's depth delay (K4A_DEPTH_DELAY_NS). Damaged blocks are skipped and counted; a file
// cut mid-cluster plays up to the cut and then ends.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/hal/camera/mkv/MkvReader.hpp"
#include "nasion/tracking/core/Expected.hpp"

namespace nasion::hal {

struct RecordedSourceOptions {
  std::size_t poolDepth = 4;         // capture buffers
  std::size_t eventCapacity = 8192;  // IMU/custom events held until drained
  bool requireCalibration = true;    // fail open() when the calibration attachment is missing
};

class RecordedSource final : public CaptureSource {
 public:
  static core::Expected<std::unique_ptr<RecordedSource>> open(
      const std::string& path, const RecordedSourceOptions& options = {});

  const SourceInfo& info() const noexcept override { return m_info; }
  ReadStatus next(PooledCapture& out) noexcept override;
  std::size_t drainEvents(std::span<DataEvent> out) noexcept override;
  SourceCounters counters() const noexcept override { return m_counters; }
  std::string lastError() const override { return m_reader->lastError(); }
  // The file ended inside an element (a cut copy, a writer that died): playback stopped there;
  // lastError() says "truncated at offset N".
  bool truncated() const noexcept { return m_truncated; }

  const mkv::RecordingInfo& recording() const noexcept { return m_reader->info(); }
  FramePool& pool() noexcept { return *m_pool; }
  std::uint64_t eventsLost() const noexcept { return m_eventsLost; }
  // Back to the start (for looping replays). Counters are kept.
  bool rewind() noexcept override;

 private:
  RecordedSource() = default;
  bool fetch(mkv::BlockRef& b) noexcept;  // the next usable block (lookahead first)
  void pushEvent(const mkv::BlockRef& b, std::int32_t track) noexcept;

  std::unique_ptr<mkv::MkvReader> m_reader;
  std::unique_ptr<FramePool> m_pool;
  SourceInfo m_info;
  SourceCounters m_counters;
  mkv::BlockRef m_lookahead;
  bool m_haveLookahead = false;
  bool m_ended = false;
  bool m_truncated = false;
  std::uint64_t m_sequence = 0;
  std::int64_t m_lastTimestampUs = 0;
  bool m_haveLast = false;
  std::uint32_t m_droppedSinceLast = 0;
  std::vector<DataEvent> m_events;  // ring, sized at open
  std::size_t m_eventHead = 0, m_eventCount = 0;
  std::uint64_t m_eventsLost = 0;
  std::vector<std::int32_t>
      m_trackRole;  // per track index: 0 color, 1 depth, 2 ir, -2 imu, k>=0 custom+10
};

}  // namespace nasion::hal
