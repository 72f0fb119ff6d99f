// One device's capture thread: reads its CaptureSource, stamps the host arrival time and hands
// each capture to the track thread through a bounded queue. A paced replay waits for each
// capture's recorded time (laid on the host clock from the run's start); as fast as possible it
// waits for room in the queue instead. Live, or paced, a full queue drops the capture and counts
// it: the tracker is behind and latency wins. The master's stage also forwards the recording's
// TMS trigger edges (its TMS_TRIGGER track) to the trigger line's EdgeSink, at their device
// times mapped to the host clock. With output.record, a copy of each capture goes to the
// recorder (RecordStage.hpp) before the hand-over.
#pragma once

#include <atomic>
#include <cstdint>

#include "nasion/firmware/RecordStage.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/hal/gpio/Gpio.hpp"

namespace nasion::firmware {

struct CaptureStageConfig {
  bool replay = true;    // a recording: pace it (or not) and run at normal priority
  bool fast = false;     // a replay as fast as possible: wait for the tracker, never drop
  double durationS = 0;  // stop after this much device time (0: the whole source)
};

class CaptureStage {
 public:
  CaptureStage(hal::CaptureSource& source, CaptureQueue& out, RunClock& clock,
               const CaptureStageConfig& config, hal::gpio::EdgeSink* triggers = nullptr,
               RecordTap* record = nullptr)
      : m_source(source),
        m_out(out),
        m_clock(clock),
        m_config(config),
        m_triggers(triggers),
        m_record(record) {}

  // The thread's body: until the source ends or stop is set.
  void run(const std::atomic<bool>& stop) noexcept;

  Heartbeat& heartbeat() noexcept { return m_heartbeat; }
  bool done() const noexcept { return m_heartbeat.finished(); }
  std::uint64_t drops() const noexcept { return m_drops.load(); }
  std::uint64_t edgesForwarded() const noexcept { return m_edges.load(); }

 private:
  bool pastDuration(std::int64_t deviceUs, std::int64_t t0) const noexcept;
  void waitUntil(std::int64_t dueNs, const std::atomic<bool>& stop) noexcept;
  void forwardTriggers(const hal::Capture& c) noexcept;
  void handOver(hal::PooledCapture& pc, const std::atomic<bool>& stop) noexcept;

  hal::CaptureSource& m_source;
  CaptureQueue& m_out;
  RunClock& m_clock;
  CaptureStageConfig m_config;
  hal::gpio::EdgeSink* m_triggers;
  RecordTap* m_record;  // output.record: a copy of each capture for the recorder
  Heartbeat m_heartbeat;
  std::atomic<std::uint64_t> m_drops{0}, m_edges{0};
};

}  // namespace nasion::firmware
