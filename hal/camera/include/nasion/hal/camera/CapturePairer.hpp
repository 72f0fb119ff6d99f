// Pairs the captures of a master and a subordinate Azure Kinect by device timestamp.
//
// In wired sync the two devices' timestamps share a time base; the subordinate's captures are
// taken subordinateDelayUs after the master's (its K4A_SUBORDINATE_DELAY_NS, e.g. 160 us so
// the two depth cameras' IR pulses do not overlap), and each device's depth may be offset from
// its color by its own depth delay, which the capture times already reflect (a capture's time is
// its color time). A subordinate capture at ts pairs with the master capture at tm when
//   |ts - (tm + subordinateDelayUs)| <= tolerance,   tolerance = half a frame period, or the
// wired-sync tolerance (syncToleranceUs) when the devices are in wired sync.
// Unmatched captures are counted and dropped, never paired anyway. Timestamps that go
// backwards or skip frames are detected per device and counted.
//
// Two policies: Every (each pair in order; offline tracking, a replay as fast as possible) and
// Newest (latency wins over completeness: the newest complete pair, the older ones skipped and
// counted; a live box and a paced replay). With masterAlone, a master whose partner is known to
// be missing (a later subordinate capture, or a later master, is already here) comes out alone,
// for the tracker to use degraded, instead of being dropped; popAlone() hands out a master that
// waited too long or whose subordinate stream ended.
//
// Fixed capacity, no heap allocation after construction; single-threaded (the pairing stage).
#pragma once

#include <cstdint>
#include <memory>

#include "nasion/hal/camera/CaptureSource.hpp"
#include "nasion/hal/camera/FramePool.hpp"

namespace nasion::hal {

enum class PairPolicy : std::uint8_t { Every, Newest };

struct PairingConfig {
  int fps = 30;
  std::int64_t subordinateDelayUs = 0;
  std::size_t queueDepth = 4;  // captures held per device while waiting for a partner
  PairPolicy policy = PairPolicy::Every;
  bool masterAlone = false;  // a master without its partner comes out alone instead of dropped
  // Wired sync: the two devices expose together, so a pair's skew is the subordinate's delay to
  // within microseconds (the SDK's green-screen example allows 100 us). A larger skew means the
  // sync is lost (a cable out, a clock that jumped): the two images were not taken together and
  // are not paired. 0: free-running devices, half a frame period.
  std::int64_t syncToleranceUs = 0;
  // Wired sync on live devices, whose host arrival times are real time: the two captures of one
  // trigger arrive within a few milliseconds of each other, whatever their device clocks read.
  // Then (1) a pair whose host arrivals are more than 3/4 of a frame period apart is not one
  // moment (a device clock that jumped by whole frames lines up other frames) and its master
  // goes alone; (2) after a device clock jumps (a firmware reset of the timestamp, a
  // subordinate restarted), kResyncPairs captures in a row matched by arrival that agree on one
  // new offset, to within the tolerance, re-synchronise the pairing on it. A subordinate in wired
  // sync exposes only on the master's pulse, so captures that keep arriving with the master's and
  // a constant offset are being triggered together: only the clock moved. Replays lay device
  // time on the host clock, where arrival says nothing new: off.
  bool resyncFromHostTimes = false;
};

struct CapturePair {
  PooledCapture master;
  PooledCapture subordinate;  // empty (no frame) for a master alone
  std::int64_t skewUs = 0;    // subordinate time - (master time + delay)
  bool alone() const noexcept { return !subordinate.frame; }
};

struct PairingCounters {
  std::uint64_t pairs = 0;
  std::uint64_t unmatchedMaster = 0;
  std::uint64_t unmatchedSubordinate = 0;
  std::uint64_t backwardsMaster = 0;  // a capture not later than the previous one: dropped
  std::uint64_t backwardsSubordinate = 0;
  std::uint64_t skippedMaster = 0;  // frames missing between consecutive captures
  std::uint64_t skippedSubordinate = 0;
  std::uint64_t masterAlone = 0;   // masters handed out without a partner (masterAlone)
  std::uint64_t skippedPairs = 0;  // older masters passed over for a newer pair (Newest)
  std::uint64_t unsynced = 0;      // wired sync: in-tolerance pairs not trusted after a sync loss
  std::uint64_t resyncs = 0;  // the clock offset re-estimated from arrival (resyncFromHostTimes)
};

class CapturePairer {
 public:
  explicit CapturePairer(const PairingConfig& config);

  void pushMaster(PooledCapture&& c) noexcept { push(0, std::move(c)); }
  void pushSubordinate(PooledCapture&& c) noexcept { push(1, std::move(c)); }
  // The next pair by the policy (or a master alone whose partner is missing), if any.
  bool pop(CapturePair& out) noexcept;
  // A waiting master alone, because its partner took too long or the subordinate's stream
  // ended: the oldest (Every), or the newest with the older ones skipped (Newest). False when no
  // master waits.
  bool popAlone(CapturePair& out) noexcept;
  // The oldest waiting master, whose partner will not come: alone with masterAlone (true), else
  // dropped and counted (false). False when no master waits.
  bool popAloneOrDrop(CapturePair& out) noexcept;
  // Host arrival time of the newest waiting master (0 when none waits).
  std::int64_t waitingMasterHostNs() const noexcept;
  std::size_t held(int device) const noexcept { return m_q[device].size; }
  bool full(int device) const noexcept { return m_q[device].size == m_config.queueDepth; }
  // Drops everything held (e.g. on a device reset); counted as unmatched.
  void clear() noexcept;

  const PairingCounters& counters() const noexcept { return m_counters; }
  std::int64_t toleranceUs() const noexcept { return m_tolerance; }
  // The subordinate's clock minus the master's beyond the delay, as the last re-sync found it.
  std::int64_t clockOffsetUs() const noexcept { return m_offsetUs; }
  static constexpr int kResyncPairs = 30;  // a second at 30 Hz

 private:
  struct Queue {
    std::unique_ptr<PooledCapture[]> items;
    std::size_t head = 0, size = 0;
    bool haveLast = false;
    std::int64_t last = 0;
  };
  void push(int device, PooledCapture&& c) noexcept;
  void dropFront(int device) noexcept;
  void releaseFront(int device) noexcept;
  PooledCapture& front(int device) noexcept;
  PooledCapture& at(int device, std::size_t i) noexcept;
  std::int64_t skewAt(std::size_t master, std::size_t sub) noexcept;
  bool popEvery(CapturePair& out) noexcept;
  bool popNewest(CapturePair& out) noexcept;
  void takeMasterAlone(CapturePair& out) noexcept;
  void takePair(CapturePair& out, std::int64_t skew) noexcept;
  void noteSkew(std::int64_t skew) noexcept;
  void noteArrival(int device, std::int64_t deviceUs, std::int64_t hostNs) noexcept;
  bool arrivedApart(std::int64_t masterHostNs, std::int64_t subordinateHostNs) const noexcept;

  PairingConfig m_config;
  std::int64_t m_tolerance;
  // Wired sync: after a skew beyond the tolerance (the sync lost), this many pairs in a row must
  // hold within it before one is trusted again; meanwhile their masters come out alone. A clock
  // running away passes through alignment once a frame period, and such a pair is two moments.
  static constexpr int kSyncSettlePairs = 30;
  int m_syncSettle = 0;
  // resyncFromHostTimes: the last captures' device and host times per device, the offset in use,
  // and the run of arrival-matched captures that agree on a different one.
  struct Arrival {
    std::int64_t deviceUs = 0, hostNs = 0;
  };
  static constexpr std::size_t kArrivals = 4;
  Arrival m_arrivals[2][kArrivals] = {};
  std::size_t m_arrivalCount[2] = {0, 0};
  std::int64_t m_offsetUs = 0;
  std::int64_t m_candidateUs = 0;
  int m_candidateRun = 0;
  Queue m_q[2];
  PairingCounters m_counters;
};

// Two sources (recordings) read in device-time order into one CapturePairer (policy Every): the
// one pairing of every offline path (`nasion track`, the benchmarks, the hil tests). A device is
// read only when the pairer holds none of its captures, so the pairer never drops a capture for
// want of room and a stream with dropped frames cannot run ahead of the other (the lock-step
// reading this replaces lost every pair once the subordinate had dropped as many frames as the
// pairer holds). The appliance's PairingStage feeds the same pairer from its capture queues, as
// fast as possible, by the same rule (it takes a device's captures only while the pairer has room).
// With masterAlone (as the appliance) a master whose partner is missing comes out alone; without,
// it is dropped and counted. Once the master's stream ended, the subordinate's rest is read and
// counted as unmatched (subordinate alone). No heap allocation after construction.
class SourcePairer {
 public:
  SourcePairer(CaptureSource& master, CaptureSource& subordinate, const PairingConfig& config);

  // The next pair (or master alone); false when both streams ended (or failed: lastError()).
  bool next(CapturePair& out) noexcept;

  const PairingCounters& counters() const noexcept { return m_pairer.counters(); }
  // Captures the sources reported damaged (skipped, the reading went on).
  std::uint64_t corrupt() const noexcept { return m_corrupt; }
  // A source that failed (ReadStatus::Failed or PoolExhausted) ended its stream early: which.
  int failedDevice() const noexcept { return m_failed; }
  std::string lastError() const;

 private:
  bool read(int device) noexcept;  // one capture into the pairer; false when the stream ended

  CaptureSource* m_sources[2];
  CapturePairer m_pairer;
  bool m_ended[2] = {false, false};
  std::uint64_t m_corrupt = 0;
  int m_failed = -1;
  ReadStatus m_failure = ReadStatus::Ok;
};

// "pairs formed N, master alone M, subordinate alone K (masters dropped D), not one moment
// (wired sync) U, clock re-synchronised Rx" (the last three only when not 0): what a pairing
// formed and skipped, for the commands' summaries.
std::string describePairing(const PairingCounters& c);

}  // namespace nasion::hal
