#include "nasion/hal/camera/recorded/RecordedSource.hpp"

#include <time.h>

#include <algorithm>
#include <cstring>

#include "nasion/hal/camera/mkv/K4aFormat.hpp"

namespace nasion::hal {

using core::makeError;

namespace {

constexpr std::int32_t kRoleColor = 0, kRoleDepth = 1, kRoleIr = 2, kRoleNone = -1;
constexpr std::int32_t kRoleCustomBase = 10;

std::int64_t monotonicNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void swap16(std::uint8_t* p, std::size_t n) noexcept {  // big-endian b16g -> host (little)
  for (std::size_t i = 0; i + 1 < n; i += 2) std::swap(p[i], p[i + 1]);
}

}  // namespace

core::Expected<std::unique_ptr<RecordedSource>> RecordedSource::open(
    const std::string& path, const RecordedSourceOptions& options) {
  auto reader = mkv::MkvReader::open(path);
  if (!reader.ok()) return reader.error();
  std::unique_ptr<RecordedSource> s(new RecordedSource());
  s->m_reader = std::move(*reader);
  const mkv::RecordingInfo& rec = s->m_reader->info();
  if (options.requireCalibration && rec.calibrationJson.empty()) {
    return makeError(path + ": the recording has no calibration attachment (" +
                     std::string(mkv::kCalibrationFileName) + ")");
  }
  if (!rec.config.colorEnabled && !rec.config.depthEnabled && !rec.config.irEnabled) {
    return makeError(path + ": the recording has no COLOR, DEPTH or IR track");
  }
  s->m_info.config = rec.config;
  s->m_info.device = rec.device;
  s->m_info.calibrationJson = rec.calibrationJson;
  FrameSizes sizes;
  if (rec.config.colorEnabled) sizes.colorBytes = maxColorBytes(rec.config);
  if (rec.config.depthEnabled) sizes.depthBytes = depthBytes(rec.config);
  if (rec.config.irEnabled) sizes.irBytes = depthBytes(rec.config);
  s->m_pool = std::make_unique<FramePool>(sizes, options.poolDepth);
  s->m_events.resize(std::max<std::size_t>(1, options.eventCapacity));
  s->m_trackRole.assign(rec.tracks.size(), kRoleNone);
  if (rec.colorTrack >= 0) s->m_trackRole[static_cast<std::size_t>(rec.colorTrack)] = kRoleColor;
  if (rec.depthTrack >= 0) s->m_trackRole[static_cast<std::size_t>(rec.depthTrack)] = kRoleDepth;
  if (rec.irTrack >= 0) s->m_trackRole[static_cast<std::size_t>(rec.irTrack)] = kRoleIr;
  if (rec.imuTrack >= 0) s->m_trackRole[static_cast<std::size_t>(rec.imuTrack)] = kImuTrack;
  for (std::size_t k = 0; k < rec.customTracks.size(); ++k) {
    s->m_trackRole[static_cast<std::size_t>(rec.customTracks[k].second)] =
        kRoleCustomBase + static_cast<std::int32_t>(k);
  }
  return s;
}

bool RecordedSource::rewind() noexcept {
  m_reader->rewind();
  m_haveLookahead = false;
  m_ended = false;
  m_haveLast = false;
  return true;
}

void RecordedSource::pushEvent(const mkv::BlockRef& b, std::int32_t track) noexcept {
  for (std::uint32_t f = 0; f < b.frameCount; ++f) {
    if (m_eventCount == m_events.size()) {  // full: the oldest goes
      m_eventHead = (m_eventHead + 1) % m_events.size();
      --m_eventCount;
      ++m_eventsLost;
    }
    DataEvent& e = m_events[(m_eventHead + m_eventCount) % m_events.size()];
    e.track = track;
    e.deviceTimestampUs = b.deviceTimestampUs;
    const std::uint32_t n = std::min<std::uint32_t>(b.frameSize, DataEvent::kMaxPayload);
    e.size = static_cast<std::uint8_t>(n);
    if (b.frameSize > DataEvent::kMaxPayload || !m_reader->readFrame(b, f, e.payload, n)) {
      // Oversized or unreadable: the block is not an event of ours.
      ++m_counters.corruptBlocks;
      continue;
    }
    if (track == kImuTrack && n >= 8) {  // IMU samples carry their own device time (ns)
      std::uint64_t ns = 0;
      for (int i = 7; i >= 0; --i) ns = (ns << 8) | e.payload[i];
      e.deviceTimestampUs = static_cast<std::int64_t>(ns / 1000);
    }
    ++m_eventCount;
  }
}

std::size_t RecordedSource::drainEvents(std::span<DataEvent> out) noexcept {
  std::size_t n = 0;
  while (n < out.size() && m_eventCount > 0) {
    out[n++] = m_events[m_eventHead];
    m_eventHead = (m_eventHead + 1) % m_events.size();
    --m_eventCount;
  }
  return n;
}

bool RecordedSource::fetch(mkv::BlockRef& b) noexcept {
  if (m_haveLookahead) {
    b = m_lookahead;
    m_haveLookahead = false;
    return true;
  }
  while (!m_ended) {
    const mkv::BlockStatus st = m_reader->nextBlock(b);
    switch (st) {
      case mkv::BlockStatus::Ok: {
        const std::int32_t role =
            b.track >= 0 ? m_trackRole[static_cast<std::size_t>(b.track)] : kRoleNone;
        if (role == kRoleColor || role == kRoleDepth || role == kRoleIr) {
          if (b.frameCount != 1) {  // video blocks carry exactly one frame
            ++m_counters.corruptBlocks;
            continue;
          }
          return true;
        }
        if (role == kImuTrack) {
          pushEvent(b, kImuTrack);
        } else if (role >= kRoleCustomBase) {
          pushEvent(b, role - kRoleCustomBase);
        }
        continue;
      }
      case mkv::BlockStatus::Corrupt:
        ++m_counters.corruptBlocks;
        continue;
      case mkv::BlockStatus::Truncated:
        m_truncated = true;
        m_ended = true;
        break;
      case mkv::BlockStatus::End:
      case mkv::BlockStatus::IoError:
        m_ended = true;
        break;
    }
  }
  return false;
}

ReadStatus RecordedSource::next(PooledCapture& out) noexcept {
  const DeviceConfig& c = m_info.config;
  const std::int64_t tolerance = framePeriodUs(c.fps) / 2;
  // Sync time: color shifted by a positive depth delay, depth/IR by a negative one, so that the
  // images of one capture line up (matroska_read.cpp does the same).
  const std::int64_t delay = c.depthDelayOffColorUs;
  auto syncTime = [&](const mkv::BlockRef& b, std::int32_t role) {
    if (role == kRoleColor) return b.deviceTimestampUs + std::max<std::int64_t>(0, delay);
    return b.deviceTimestampUs - std::min<std::int64_t>(0, delay);
  };

  mkv::BlockRef b;
  if (!fetch(b)) return ReadStatus::EndOfStream;
  FrameHandle frame = m_pool->acquire();
  Capture cap;
  const std::int64_t t0 = syncTime(b, m_trackRole[static_cast<std::size_t>(b.track)]);
  bool have[3] = {false, false, false};
  for (;;) {
    const std::int32_t role = m_trackRole[static_cast<std::size_t>(b.track)];
    const std::int64_t t = syncTime(b, role);
    if (have[role] || t - t0 > tolerance || t0 - t > tolerance) {
      m_lookahead = b;  // belongs to the next capture
      m_haveLookahead = true;
      break;
    }
    have[role] = true;
    if (frame) {
      FrameBuffer& fb = frame.buffer();
      std::span<std::uint8_t> dst = role == kRoleColor   ? fb.color
                                    : role == kRoleDepth ? fb.depth
                                                         : fb.ir;
      ImageView& v = role == kRoleColor ? cap.color : role == kRoleDepth ? cap.depth : cap.ir;
      const bool sized = role == kRoleColor ? (c.colorFormat == ColorFormat::Mjpg ||
                                               b.frameSize == rawColorBytes(c))
                                            : b.frameSize == depthBytes(c);
      if (sized && m_reader->readFrame(b, 0, dst.data(), dst.size())) {
        const auto size = core::imageSize(c.colorResolution);
        const auto dsize = core::imageSize(c.depthMode);
        v.data = dst.data();
        v.size = b.frameSize;
        v.deviceTimestampUs = b.deviceTimestampUs;
        if (role == kRoleColor) {
          v.width = size.width;
          v.height = size.height;
          v.strideBytes = colorStrideBytes(c);
        } else {
          swap16(dst.data(), b.frameSize);
          v.width = dsize.width;
          v.height = dsize.height;
          v.strideBytes = dsize.width * 2;
        }
      } else {
        ++m_counters.corruptBlocks;  // wrong size for its mode, or unreadable: skipped
      }
    }
    if (!fetch(b)) break;
  }

  if (!frame) {
    ++m_counters.dropped;
    ++m_droppedSinceLast;
    m_haveLast = true;  // the dropped capture's time, so it is not counted again as a gap
    m_lastTimestampUs = t0;
    return ReadStatus::PoolExhausted;
  }
  if ((c.colorEnabled && !cap.color.present()) || (c.depthEnabled && !cap.depth.present()) ||
      (c.irEnabled && !cap.ir.present())) {
    ++m_counters.incompleteCaptures;
  }
  cap.deviceTimestampUs = cap.color.present()   ? cap.color.deviceTimestampUs
                          : cap.depth.present() ? cap.depth.deviceTimestampUs
                                                : cap.ir.deviceTimestampUs;
  if (!cap.color.present() && !cap.depth.present() && !cap.ir.present()) cap.deviceTimestampUs = t0;
  if (m_haveLast) {
    const std::int64_t dt = cap.deviceTimestampUs - m_lastTimestampUs;
    const std::int64_t period = framePeriodUs(c.fps);
    if (dt <= 0) {
      ++m_counters.timestampBackwards;
    } else if (dt > period + period / 2) {
      const auto missing = static_cast<std::uint64_t>((dt + period / 2) / period - 1);
      m_counters.timestampGaps += missing;
      m_droppedSinceLast += static_cast<std::uint32_t>(missing);
    }
  }
  m_haveLast = true;
  m_lastTimestampUs = cap.deviceTimestampUs;
  cap.hostTimestampNs = monotonicNs();
  cap.sequence = m_sequence++;
  cap.droppedBefore = m_droppedSinceLast;
  m_droppedSinceLast = 0;
  ++m_counters.captures;
  out.capture = cap;
  out.frame = std::move(frame);
  return ReadStatus::Ok;
}

}  // namespace nasion::hal
