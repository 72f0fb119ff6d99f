#include "nasion/firmware/PairingStage.hpp"

namespace nasion::firmware {

namespace {
hal::PairingConfig pairingConfig(const PairingStageConfig& c) {
  hal::PairingConfig p;
  p.fps = c.fps;
  p.subordinateDelayUs = c.subordinateDelayUs;
  p.queueDepth = c.holdPerDevice;
  p.syncToleranceUs = c.syncToleranceUs;
  p.resyncFromHostTimes = c.resyncFromHostTimes;
  p.policy = c.fast ? hal::PairPolicy::Every : hal::PairPolicy::Newest;
  p.masterAlone = true;
  return p;
}
}  // namespace

PairingStage::PairingStage(CaptureQueue& master, CaptureQueue& subordinate,
                           const Heartbeat& masterCapture, const Heartbeat& subordinateCapture,
                           const PairingStageConfig& config)
    : m_queues{&master, &subordinate},
      m_captures{&masterCapture, &subordinateCapture},
      m_config(config),
      m_maxWaitNs(2 * hal::framePeriodUs(config.fps) * 1000),
      m_pairer(pairingConfig(config)) {}

void PairingStage::take(int device) noexcept {
  hal::PooledCapture c;
  // As fast as possible nothing may be dropped, so take only what the pairer can hold.
  while ((!m_config.fast || !m_pairer.full(device)) && m_queues[device]->pop(c)) {
    if (device == 0) {
      m_pairer.pushMaster(std::move(c));
    } else {
      m_pairer.pushSubordinate(std::move(c));
    }
  }
}

bool PairingStage::ended(int device) const noexcept {
  return m_captures[device]->finished() && m_queues[device]->size() == 0;
}

PairingOutcome PairingStage::next(hal::CapturePair& out, std::int64_t nowNs) noexcept {
  take(0);
  take(1);
  if (m_pairer.pop(out)) return PairingOutcome::Work;
  // A master whose partner will not come: the subordinate's stream ended, or (live and paced) it
  // waited more than two frame periods.
  const bool subordinateGone = ended(1) && m_pairer.held(1) == 0;
  const std::int64_t waiting = m_pairer.waitingMasterHostNs();
  const bool tooLong = !m_config.fast && waiting != 0 && nowNs - waiting > m_maxWaitNs;
  if ((subordinateGone || tooLong) && m_pairer.popAlone(out)) {
    return PairingOutcome::Work;
  }
  // The master's stream ended and nothing of it is held: no work can come any more (a
  // subordinate capture is never tracked alone). Not waiting for the subordinate's end: with a
  // longer subordinate recording, as fast as possible, its capture stage waits for room in a queue
  // no one empties, and its stream would never end (the hang of a master shorter than the
  // subordinate). What it still holds or sends is released when the topology stops.
  if (ended(0) && m_pairer.held(0) == 0) return PairingOutcome::Ended;
  return PairingOutcome::Idle;
}

}  // namespace nasion::firmware
