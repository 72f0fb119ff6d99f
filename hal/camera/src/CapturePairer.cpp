#include "nasion/hal/camera/CapturePairer.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace nasion::hal {

CapturePairer::CapturePairer(const PairingConfig& config)
    : m_config(config),
      m_tolerance(config.syncToleranceUs > 0
                      ? std::min(config.syncToleranceUs, framePeriodUs(config.fps) / 2)
                      : framePeriodUs(config.fps) / 2) {
  m_config.queueDepth = std::max<std::size_t>(1, config.queueDepth);
  for (Queue& q : m_q) q.items = std::make_unique<PooledCapture[]>(m_config.queueDepth);
}

PooledCapture& CapturePairer::front(int device) noexcept {
  Queue& q = m_q[device];
  return q.items[q.head];
}

void CapturePairer::dropFront(int device) noexcept {
  releaseFront(device);
  ++(device == 0 ? m_counters.unmatchedMaster : m_counters.unmatchedSubordinate);
}

void CapturePairer::push(int device, PooledCapture&& c) noexcept {
  Queue& q = m_q[device];
  const std::int64_t t = c.capture.deviceTimestampUs;
  const std::int64_t period = framePeriodUs(m_config.fps);
  if (q.haveLast) {
    if (t <= q.last) {
      ++(device == 0 ? m_counters.backwardsMaster : m_counters.backwardsSubordinate);
      return;  // out of order: cannot be paired in sequence; dropped (its buffer is released)
    }
    if (t - q.last > period + period / 2) {
      const auto missing = static_cast<std::uint64_t>((t - q.last + period / 2) / period - 1);
      (device == 0 ? m_counters.skippedMaster : m_counters.skippedSubordinate) += missing;
    }
  }
  q.haveLast = true;
  q.last = t;
  if (m_config.resyncFromHostTimes && m_config.syncToleranceUs > 0)
    noteArrival(device, t, c.capture.hostTimestampNs);
  if (q.size == m_config.queueDepth) {
    if (m_config.policy == PairPolicy::Newest && device == 0) {
      releaseFront(0);  // a newer master is here: the oldest is skipped, as pop() would
      ++m_counters.skippedPairs;
    } else {
      dropFront(device);  // its partner never came
    }
  }
  q.items[(q.head + q.size) % m_config.queueDepth] = std::move(c);
  ++q.size;
}

PooledCapture& CapturePairer::at(int device, std::size_t i) noexcept {
  Queue& q = m_q[device];
  return q.items[(q.head + i) % m_config.queueDepth];
}

std::int64_t CapturePairer::skewAt(std::size_t master, std::size_t sub) noexcept {
  return at(1, sub).capture.deviceTimestampUs -
         (at(0, master).capture.deviceTimestampUs + m_config.subordinateDelayUs + m_offsetUs);
}

void CapturePairer::noteArrival(int device, std::int64_t deviceUs, std::int64_t hostNs) noexcept {
  const std::int64_t period = framePeriodUs(m_config.fps);
  // The other device's capture that arrived nearest this one, within a third of a frame period:
  // the same trigger's (the earlier of the two finds none, the later one its partner).
  const int other = 1 - device;
  const Arrival* partner = nullptr;
  std::int64_t best = period * 1000 / 3;
  for (std::size_t i = 0; i < m_arrivalCount[other]; ++i) {
    const std::int64_t apart = std::abs(m_arrivals[other][i].hostNs - hostNs);
    if (apart < best) {
      best = apart;
      partner = &m_arrivals[other][i];
    }
  }
  Arrival* mine = m_arrivals[device];
  std::copy_backward(mine, mine + kArrivals - 1, mine + kArrivals);
  mine[0] = {deviceUs, hostNs};
  m_arrivalCount[device] = std::min(kArrivals, m_arrivalCount[device] + 1);
  if (partner == nullptr || hostNs == 0 || partner->hostNs == 0) return;
  const std::int64_t masterUs = device == 0 ? deviceUs : partner->deviceUs;
  const std::int64_t subUs = device == 0 ? partner->deviceUs : deviceUs;
  const std::int64_t skew = subUs - (masterUs + m_config.subordinateDelayUs + m_offsetUs);
  if (std::abs(skew) <= m_tolerance) {
    m_candidateRun = 0;  // in sync on the offset in use
    return;
  }
  if (m_candidateRun > 0 && std::abs(skew - m_candidateUs) <= m_tolerance) {
    ++m_candidateRun;
  } else {
    m_candidateUs = skew;
    m_candidateRun = 1;
  }
  if (m_candidateRun >= kResyncPairs) {
    m_offsetUs += m_candidateUs;
    m_candidateRun = 0;
    m_syncSettle = 0;  // the run just shown is the settling
    ++m_counters.resyncs;
  }
}

bool CapturePairer::arrivedApart(std::int64_t masterHostNs,
                                 std::int64_t subordinateHostNs) const noexcept {
  if (!m_config.resyncFromHostTimes || m_config.syncToleranceUs <= 0 || masterHostNs == 0 ||
      subordinateHostNs == 0)
    return false;
  return std::abs(masterHostNs - subordinateHostNs) > framePeriodUs(m_config.fps) * 750;
}

void CapturePairer::releaseFront(int device) noexcept {
  Queue& q = m_q[device];
  q.items[q.head] = PooledCapture{};  // gives the buffer back to its pool
  q.head = (q.head + 1) % m_config.queueDepth;
  --q.size;
}

void CapturePairer::noteSkew(std::int64_t skew) noexcept {
  // The two fronts are one moment's captures (within half a frame period) but not in sync.
  if (m_config.syncToleranceUs > 0 && std::abs(skew) > m_tolerance &&
      std::abs(skew) <= framePeriodUs(m_config.fps) / 2)
    m_syncSettle = kSyncSettlePairs;
}

void CapturePairer::takePair(CapturePair& out, std::int64_t skew) noexcept {
  const bool apart =
      arrivedApart(front(0).capture.hostTimestampNs, front(1).capture.hostTimestampNs);
  if ((m_syncSettle > 0 || apart) && m_config.masterAlone) {
    if (m_syncSettle > 0) --m_syncSettle;
    ++m_counters.unsynced;
    releaseFront(1);
    takeMasterAlone(out);
    return;
  }
  out.master = std::move(front(0));
  out.subordinate = std::move(front(1));
  out.skewUs = skew;
  releaseFront(0);
  releaseFront(1);
  ++m_counters.pairs;
}

void CapturePairer::takeMasterAlone(CapturePair& out) noexcept {
  out.master = std::move(front(0));
  out.subordinate = PooledCapture{};
  out.skewUs = 0;
  releaseFront(0);
  ++m_counters.masterAlone;
}

bool CapturePairer::pop(CapturePair& out) noexcept {
  return m_config.policy == PairPolicy::Newest ? popNewest(out) : popEvery(out);
}

bool CapturePairer::popEvery(CapturePair& out) noexcept {
  while (m_q[0].size > 0 && m_q[1].size > 0) {
    const std::int64_t skew = skewAt(0, 0);
    noteSkew(skew);
    if (skew < -m_tolerance) {
      dropFront(1);  // the subordinate capture is older than any master capture still coming
    } else if (skew > m_tolerance) {
      if (m_config.masterAlone) {
        takeMasterAlone(out);  // the subordinate is ahead: this master's partner is missing
        return true;
      }
      dropFront(0);
    } else {
      takePair(out, skew);
      return true;
    }
  }
  return false;
}

bool CapturePairer::popNewest(CapturePair& out) noexcept {
  while (m_q[0].size > 0 && m_q[1].size > 0 && skewAt(0, 0) < -m_tolerance) dropFront(1);
  const std::size_t nm = m_q[0].size, ns = m_q[1].size;
  if (nm == 0) return false;
  // The newest master with its partner here; the masters before it are skipped.
  for (std::size_t i = nm; i-- > 0;) {
    for (std::size_t j = 0; j < ns; ++j) {
      const std::int64_t skew = skewAt(i, j);
      noteSkew(skew);
      if (std::abs(skew) > m_tolerance) continue;
      for (std::size_t k = 0; k < i; ++k, ++m_counters.skippedPairs) releaseFront(0);
      for (std::size_t k = 0; k < j; ++k) dropFront(1);
      takePair(out, skew);
      return true;
    }
  }
  if (!m_config.masterAlone) return false;
  // No pair: the newest master whose partner is known to be missing, because a later master or
  // a later subordinate capture is already here.
  const bool laterSub = ns > 0 && skewAt(nm - 1, ns - 1) > m_tolerance;
  const std::size_t alone = laterSub ? nm - 1 : nm >= 2 ? nm - 2 : nm;
  if (alone == nm) return false;
  for (std::size_t k = 0; k < alone; ++k, ++m_counters.skippedPairs) releaseFront(0);
  while (m_q[1].size > 0 && skewAt(0, 0) <= m_tolerance) dropFront(1);
  takeMasterAlone(out);
  return true;
}

bool CapturePairer::popAlone(CapturePair& out) noexcept {
  if (m_q[0].size == 0) return false;
  while (m_config.policy == PairPolicy::Newest && m_q[0].size > 1) {
    releaseFront(0);
    ++m_counters.skippedPairs;
  }
  takeMasterAlone(out);
  return true;
}

bool CapturePairer::popAloneOrDrop(CapturePair& out) noexcept {
  if (m_q[0].size == 0) return false;
  if (m_config.masterAlone) {
    takeMasterAlone(out);
    return true;
  }
  dropFront(0);
  return false;
}

std::int64_t CapturePairer::waitingMasterHostNs() const noexcept {
  const Queue& q = m_q[0];
  if (q.size == 0) return 0;
  return q.items[(q.head + q.size - 1) % m_config.queueDepth].capture.hostTimestampNs;
}

void CapturePairer::clear() noexcept {
  for (int d = 0; d < 2; ++d) {
    while (m_q[d].size > 0) dropFront(d);
    m_q[d].haveLast = false;
  }
}

SourcePairer::SourcePairer(CaptureSource& master, CaptureSource& subordinate,
                           const PairingConfig& config)
    : m_sources{&master, &subordinate}, m_pairer([&] {
        PairingConfig c = config;
        c.policy = PairPolicy::Every;
        return c;
      }()) {}

bool SourcePairer::read(int device) noexcept {
  while (!m_ended[device]) {
    PooledCapture c;
    const ReadStatus st = m_sources[device]->next(c);
    if (st == ReadStatus::Ok) {
      if (device == 0) {
        m_pairer.pushMaster(std::move(c));
      } else {
        m_pairer.pushSubordinate(std::move(c));
      }
      return true;
    }
    if (st == ReadStatus::Corrupt) {
      ++m_corrupt;
      continue;
    }
    if (st != ReadStatus::EndOfStream) {
      m_failed = device;
      m_failure = st;
    }
    m_ended[device] = true;
  }
  return false;
}

bool SourcePairer::next(CapturePair& out) noexcept {
  for (;;) {
    if (m_pairer.pop(out)) return true;
    // pop() resolves every pair of fronts: one of the queues is empty. Read that device.
    if (m_pairer.held(0) == 0 && !read(0)) {
      // The master's stream ended: the subordinate's rest has no partner; read and count it.
      while (m_pairer.held(1) > 0 || read(1)) m_pairer.clear();
      return false;
    }
    if (m_pairer.held(1) == 0 && !read(1)) {
      // The subordinate's stream ended: the held master is alone (or dropped and counted).
      if (m_pairer.held(0) > 0 && m_pairer.popAloneOrDrop(out)) return true;
    }
  }
}

std::string SourcePairer::lastError() const {
  if (m_failed < 0) return {};
  const std::string e = m_sources[m_failed]->lastError();
  return std::string(m_failed == 0 ? "master" : "subordinate") + ": " + toString(m_failure) +
         (e.empty() ? "" : ": " + e);
}

std::string describePairing(const PairingCounters& c) {
  char buf[256];
  const auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  const int n = std::snprintf(
      buf, sizeof buf, "pairs formed %llu, master alone %llu, subordinate alone %llu%s", u(c.pairs),
      u(c.masterAlone), u(c.unmatchedSubordinate), c.unmatchedMaster ? " (masters dropped " : "");
  std::string s(buf, static_cast<std::size_t>(std::max(0, n)));
  if (c.unmatchedMaster) s += std::to_string(c.unmatchedMaster) + ")";
  if (c.unsynced) s += ", not one moment (wired sync) " + std::to_string(c.unsynced);
  if (c.resyncs) s += ", clock re-synchronised " + std::to_string(c.resyncs) + "x";
  return s;
}

}  // namespace nasion::hal
