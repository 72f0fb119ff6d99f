#include "nasion/firmware/RecordStage.hpp"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "nasion/hal/camera/TriggerTrack.hpp"

namespace nasion::firmware {

namespace {

hal::FrameSizes sizesOf(const hal::DeviceConfig& c) {
  hal::FrameSizes s;
  if (c.colorEnabled) s.colorBytes = hal::maxColorBytes(c);
  if (c.depthEnabled) s.depthBytes = hal::depthBytes(c);
  if (c.irEnabled) s.irBytes = hal::depthBytes(c);
  return s;
}

// The image's bytes into the buffer; false when they do not fit (a mode the pool was not sized
// for: never from a source of this configuration).
bool copyImage(const hal::ImageView& from, std::span<std::uint8_t> into, hal::ImageView& to) {
  to = from;
  if (!from.present()) return true;
  if (from.size > into.size()) return false;
  std::memcpy(into.data(), from.data, from.size);
  to.data = into.data();
  return true;
}

}  // namespace

hal::mkv::RecordingSpec recordingSpecOf(const hal::SourceInfo& info, bool master) {
  hal::mkv::RecordingSpec rs;
  rs.config = info.config;
  rs.device = info.device;
  rs.calibrationJson = info.calibrationJson;
  // The master's recording carries the TMS trigger track, as the box's sessions do.
  if (master) rs.customTracks.push_back({hal::kTriggerTrackName, hal::kTriggerCodecId, {}});
  return rs;
}

RecordTap::RecordTap(const hal::DeviceConfig& config) : m_pool(sizesOf(config), kDepth) {}

bool RecordTap::offer(const hal::Capture& c) noexcept {
  m_newestUs.store(c.deviceTimestampUs);
  hal::PooledCapture pc;
  pc.frame = m_pool.acquire();
  if (!pc.frame) {
    m_dropped.fetch_add(1);  // every buffer is queued: the recorder is behind
    return false;
  }
  const hal::FrameBuffer& b = pc.frame.buffer();
  pc.capture = c;
  if (!copyImage(c.color, b.color, pc.capture.color) ||
      !copyImage(c.depth, b.depth, pc.capture.depth) || !copyImage(c.ir, b.ir, pc.capture.ir) ||
      !m_queue.tryPush(pc)) {
    m_dropped.fetch_add(1);
    return false;
  }
  return true;
}

RecordStage::RecordStage(std::string dir, const hal::SourceInfo& master,
                         const hal::SourceInfo& subordinate)
    : m_dir(std::move(dir)),
      m_taps{std::make_unique<RecordTap>(master.config),
             std::make_unique<RecordTap>(subordinate.config)} {}

RecordStage::~RecordStage() = default;

core::Expected<std::unique_ptr<RecordStage>> RecordStage::create(
    const std::string& dir, const hal::SourceInfo& master, const hal::SourceInfo& subordinate) {
  std::unique_ptr<RecordStage> r(new RecordStage(dir, master, subordinate));
  const char* names[2] = {"/master.mkv", "/subordinate.mkv"};
  const hal::SourceInfo* infos[2] = {&master, &subordinate};
  for (int d = 0; d < 2; ++d) {
    auto w = hal::mkv::MkvWriter::create(dir + names[d], recordingSpecOf(*infos[d], d == 0));
    if (!w.ok()) return core::makeError("output.record: " + w.error().message);
    r->m_writers[d] = std::move(w.value());
  }
  return r;
}

void RecordStage::fail(const std::string& what) noexcept {
  if (m_failed) return;
  m_failed = true;
  m_counters.error = what;
  std::fprintf(stderr, "\nnasion run: the recording stopped (tracking goes on): %s\n",
               what.c_str());
}

void RecordStage::writePulsesUpTo(std::int64_t deviceUs) noexcept {
  for (;;) {
    if (!m_havePulse && !(m_havePulse = m_pulses.pop(m_pulse))) return;
    if (m_pulse.deviceUs > deviceUs) return;
    m_havePulse = false;
    // A pulse more than a Matroska cluster behind what is written cannot go in any more (it
    // came later than kHoldUs), nor one that had no device time (no capture yet).
    if (m_failed || m_pulse.deviceUs == 0 ||
        m_pulse.deviceUs < m_lastMasterUs - hal::mkv::kMaxClusterLengthUs + 2'000) {
      ++m_counters.pulsesMissed;
      continue;
    }
    const auto block = hal::encodeTrigger({m_pulse.index, 1, 0});
    // A pulse the writer refuses (older than what it has written) is missed, counted; the
    // recording goes on.
    if (!m_writers[0]->writeCustom(0, m_pulse.deviceUs, block).ok()) {
      ++m_counters.pulsesMissed;
      continue;
    }
    ++m_counters.pulses;
  }
}

bool RecordStage::step(bool finishing) noexcept {
  bool wrote = false;
  for (int d = 0; d < 2; ++d) {
    if (!m_holding[d]) m_holding[d] = m_taps[d]->take(m_held[d]);
    if (!m_holding[d]) continue;
    const std::int64_t t = m_held[d].capture.deviceTimestampUs;
    // The master's captures wait for the pulses of their time (the subordinate's have none).
    if (d == 0 && !finishing && t > m_taps[0]->newestUs() - kHoldUs) continue;
    if (d == 0) writePulsesUpTo(t);
    if (!m_failed) {
      if (core::Status s = m_writers[d]->writeCapture(m_held[d].capture); !s.ok()) {
        fail(m_dir + (d == 0 ? "/master.mkv: " : "/subordinate.mkv: ") + s.error().message);
      } else {
        ++m_counters.written[d];
        if (d == 0) m_lastMasterUs = t;
      }
    }
    m_held[d].frame.reset();
    m_holding[d] = false;
    wrote = true;
  }
  return wrote;
}

void RecordStage::run(const std::function<bool()>& producersDone) noexcept {
  for (;;) {
    const bool finishing = producersDone();
    if (step(finishing)) continue;
    if (finishing) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  writePulsesUpTo(INT64_MAX);
  for (int d = 0; d < 2; ++d) {
    if (core::Status s = m_writers[d]->close(); !s.ok() && !m_failed)
      fail(m_dir + (d == 0 ? "/master.mkv: " : "/subordinate.mkv: ") + s.error().message);
    m_counters.dropped[d] = m_taps[d]->dropped();
  }
  m_done.store(true);
}

}  // namespace nasion::firmware
