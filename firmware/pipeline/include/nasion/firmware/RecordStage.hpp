// `nasion run --record DIR` (output.record): the session being tracked, recorded alongside in the
// format `nasion record` writes (hal/camera/mkv: k4arecorder's Matroska layout, with the TMS
// pulses in the master's TMS_TRIGGER track), so that it replays through `nasion run --replay`.
//
// The tracker neither waits for the recorder nor lends it buffers: each capture thread copies its
// capture into the recorder's own pool (RecordTap::offer: a memcpy, no allocation) and queues it;
// the record thread writes. A recorder that falls behind (a slow disk) loses captures from the
// recording, counted, never from the tracker; a recording that fails stops, said once, while the
// run goes on. The pulses reach the recorder from the pulse.io stage after their pose was found
// (up to ~150 ms after the edge), so the master's captures are held back kHoldUs before they are
// written, and each pulse goes in at its device time, in order with the images.
//
// The record thread writes through libmatroska, which allocates: recording is a service mode,
// outside the steady-state pipeline of the allocation tests (the capture threads' side is
// allocation-free).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "nasion/firmware/SpscQueue.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/hal/camera/FramePool.hpp"
#include "nasion/hal/camera/mkv/MkvWriter.hpp"

namespace nasion::firmware {

// What a device's recording is made with (as `nasion record`): its modes, identity and factory
// calibration; the master's also the TMS trigger track.
hal::mkv::RecordingSpec recordingSpecOf(const hal::SourceInfo& info, bool master);

// One device's side: the capture thread offers, the record thread takes.
class RecordTap {
 public:
  // Buffers: kHoldUs at 30 fps held back, and as much again for the disk's hiccups.
  static constexpr std::size_t kDepth = 16;
  explicit RecordTap(const hal::DeviceConfig& config);

  // Capture thread: a copy of c queued for the recorder; false (counted) when it is behind.
  bool offer(const hal::Capture& c) noexcept;
  bool take(hal::PooledCapture& out) noexcept { return m_queue.pop(out); }
  std::uint64_t dropped() const noexcept { return m_dropped.load(); }
  std::int64_t newestUs() const noexcept { return m_newestUs.load(); }

 private:
  hal::FramePool m_pool;
  SpscQueue<hal::PooledCapture, kDepth> m_queue;
  std::atomic<std::uint64_t> m_dropped{0};
  std::atomic<std::int64_t> m_newestUs{INT64_MIN};
};

// A TMS pulse for the trigger track: its index in the run and its device time.
struct RecordedPulse {
  std::uint32_t index = 0;
  std::int64_t deviceUs = 0;
};
using RecordPulseQueue = SpscQueue<RecordedPulse, 1024>;

struct RecordCounters {
  std::uint64_t written[2] = {0, 0};  // captures in master.mkv, subordinate.mkv
  std::uint64_t dropped[2] = {0, 0};  // captures the recorder was too far behind for
  std::uint64_t pulses = 0;           // pulses in the trigger track
  std::uint64_t pulsesMissed = 0;     // pulses that came too late for the track, or without time
  std::string error;                  // the first failure (the recording stopped there)
};

class RecordStage {
 public:
  // How far behind the newest master capture its captures are written: the pulses' delay.
  static constexpr std::int64_t kHoldUs = 250'000;

  // Opens DIR/master.mkv and DIR/subordinate.mkv for the two sources.
  static core::Expected<std::unique_ptr<RecordStage>> create(const std::string& dir,
                                                             const hal::SourceInfo& master,
                                                             const hal::SourceInfo& subordinate);
  RecordStage(const RecordStage&) = delete;
  RecordStage& operator=(const RecordStage&) = delete;
  ~RecordStage();

  RecordTap& tap(int device) noexcept { return *m_taps[device]; }
  RecordPulseQueue& pulses() noexcept { return m_pulses; }

  // The record thread: writes until producersDone() (the capture and pulse.io stages ended) and
  // all is written; then closes the files.
  void run(const std::function<bool()>& producersDone) noexcept;
  bool done() const noexcept { return m_done.load(); }
  // After run() returned.
  const RecordCounters& counters() const noexcept { return m_counters; }
  const std::string& dir() const noexcept { return m_dir; }

 private:
  RecordStage(std::string dir, const hal::SourceInfo& master, const hal::SourceInfo& subordinate);
  bool step(bool finishing) noexcept;  // true: something was written
  void writePulsesUpTo(std::int64_t deviceUs) noexcept;
  void fail(const std::string& what) noexcept;

  std::string m_dir;
  std::unique_ptr<RecordTap> m_taps[2];
  std::unique_ptr<hal::mkv::MkvWriter> m_writers[2];
  RecordPulseQueue m_pulses;
  hal::PooledCapture m_held[2];  // popped, not yet written
  bool m_holding[2] = {false, false};
  RecordedPulse m_pulse;  // popped, not yet written
  bool m_havePulse = false;
  std::int64_t m_lastMasterUs = INT64_MIN;
  RecordCounters m_counters;
  bool m_failed = false;
  std::atomic<bool> m_done{false};
};

}  // namespace nasion::firmware
