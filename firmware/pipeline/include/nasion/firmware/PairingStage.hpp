// Pairing, on the track thread: takes the two capture queues into hal::CapturePairer and hands
// the tracker its next work, a master and subordinate pair or a master alone (degraded). Live and
// paced, the policy is the newest pair (older ones skipped and counted), and a master whose
// partner has not come within two frame periods goes alone; as fast as possible, every capture in
// order. When the master's capture stage is done and every master held was handed out, the
// stream ended (the subordinate's rest is of no use alone, and need not end first).
#pragma once

#include <cstdint>

#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/camera/CapturePairer.hpp"

namespace nasion::firmware {

struct PairingStageConfig {
  int fps = 30;
  std::int64_t subordinateDelayUs = 0;
  bool fast = false;                 // every capture in order, none skipped
  std::size_t holdPerDevice = 2;     // captures held per device while waiting for a partner
  std::int64_t syncToleranceUs = 0;  // hal::PairingConfig::syncToleranceUs
  bool resyncFromHostTimes = false;  // hal::PairingConfig::resyncFromHostTimes (live devices)
};

enum class PairingOutcome : std::uint8_t { Work, Idle, Ended };

class PairingStage {
 public:
  // The heartbeats are the capture stages' (finished: that device's stream ended).
  PairingStage(CaptureQueue& master, CaptureQueue& subordinate, const Heartbeat& masterCapture,
               const Heartbeat& subordinateCapture, const PairingStageConfig& config);

  // Moves what the capture queues hold into the pairer and gives the next work, if any.
  PairingOutcome next(hal::CapturePair& out, std::int64_t nowNs) noexcept;

  const hal::PairingCounters& counters() const noexcept { return m_pairer.counters(); }

 private:
  void take(int device) noexcept;
  bool ended(int device) const noexcept;

  CaptureQueue* m_queues[2];
  const Heartbeat* m_captures[2];
  PairingStageConfig m_config;
  std::int64_t m_maxWaitNs;
  hal::CapturePairer m_pairer;
};

}  // namespace nasion::firmware
