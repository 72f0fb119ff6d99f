#include "nasion/firmware/PoseStage.hpp"

#include <algorithm>
#include <chrono>
#include <thread>

#include <time.h>

namespace nasion::firmware {

namespace {
// CLOCK_REALTIME minus CLOCK_MONOTONIC now: maps a capture's arrival to wall time (HeadPose's
// host_wall_ns, the ROS mirror's stamp). Read per pose, so a clock step (NTP) shows at once.
std::int64_t wallMinusMonotonicNs() noexcept {
  timespec w{}, m{};
  clock_gettime(CLOCK_REALTIME, &w);
  clock_gettime(CLOCK_MONOTONIC, &m);
  return (static_cast<std::int64_t>(w.tv_sec) - m.tv_sec) * 1'000'000'000 + (w.tv_nsec - m.tv_nsec);
}
}  // namespace

comms::TrackingStatus statusFor(PipelineState s, std::uint8_t degraded) noexcept {
  if ((degraded & track::kCalibrationSuspect) && s != PipelineState::Fault)
    return comms::TrackingStatus::CalibrationSuspect;
  switch (s) {
    case PipelineState::Tracking:
      return comms::TrackingStatus::Tracking;
    case PipelineState::Coasting:
      return comms::TrackingStatus::Coasting;
    case PipelineState::Degraded:
      if (degraded & track::kLandmarksUnusable) return comms::TrackingStatus::DegradedDepthOnly;
      if (degraded & (track::kMasterColorMissing | track::kSubordinateColorMissing))
        return comms::TrackingStatus::DegradedMonocular;
      return comms::TrackingStatus::DegradedStereoOnly;
    case PipelineState::Fault:
      return comms::TrackingStatus::Fault;
    case PipelineState::Lost:
      return comms::TrackingStatus::Lost;
    default:
      return comms::TrackingStatus::Init;
  }
}

comms::TrackingMethod methodFor(track::Method m) noexcept {
  switch (m) {
    case track::Method::Fused:
      return comms::TrackingMethod::Fused;
    case track::Method::Stereo:
    case track::Method::StereoPhm:
      return comms::TrackingMethod::Stereo;
    case track::Method::DepthPhm:
      return comms::TrackingMethod::Depth;
    case track::Method::Mono:
    case track::Method::MonoPhm:
      return comms::TrackingMethod::Monocular;
    case track::Method::Marle:
      return comms::TrackingMethod::Marle;
  }
  return comms::TrackingMethod::None;
}

void PoseStage::run(const std::atomic<bool>& stop) noexcept {
  hal::CapturePair work;
  while (!stop.load()) {
    if (m_config.stallAfter == 0 || m_seq < m_config.stallAfter) m_heartbeat.beat();
    const std::int64_t now = monotonicNs();
    if (m_states.applyRequests()) emitStatus(now);
    const PairingOutcome o = m_pairing.next(work, now);
    countSkips();
    if (o == PairingOutcome::Ended) break;
    if (o == PairingOutcome::Work) {
      process(work);
    } else {
      if (m_states.onIdle(now)) emitStatus(now);
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  m_heartbeat.finish();
}

void PoseStage::countSkips() noexcept {
  const std::uint64_t skips = m_pairing.counters().skippedPairs;
  if (skips == m_skipsSeen) return;
  (m_detected ? m_skippedAcq : m_skippedTrk).fetch_add(skips - m_skipsSeen);
  m_skipsSeen = skips;
}

void PoseStage::emitStatus(std::int64_t nowNs) noexcept {
  PoseOut p;
  p.statusOnly = true;
  p.transition = true;
  p.pose.deviceTimeUs =
      m_lastFrameNs == 0 ? 0 : m_lastDeviceUs + (nowNs - m_lastFrameNs) / 1000;  // estimated
  p.pose.hostMonotonicNs = nowNs;
  p.pose.valid = false;
  p.pose.status = statusFor(m_states.state(), 0);
  p.pose.method = methodFor(m_config.method);
  p.captureNs = nowNs;
  p.state = m_states.state();
  p.reason = m_states.reason();
  if (!m_out.tryPush(p)) m_publishDrops.fetch_add(1);
}

void PoseStage::process(hal::CapturePair& work) noexcept {
  hal::PooledCapture& m = work.master;
  hal::PooledCapture* s = work.alone() ? nullptr : &work.subordinate;
  // Latency runs from when the pair was complete (the later of its two captures): the tracker
  // cannot start before both images exist.
  const std::int64_t pairNs = s ? std::max(m.capture.hostTimestampNs, s->capture.hostTimestampNs)
                                : m.capture.hostTimestampNs;
  StageTimes times;
  const track::TrackResult r = m_track.process(&m.capture, s ? &s->capture : nullptr, &times);
  m_stats.recordStages(m_seq, times.decodeMs, times.trackMs,
                       static_cast<double>(monotonicNs() - pairNs) * 1e-6);
  m_detected = r.outcome == track::Outcome::Acquired || r.outcome == track::Outcome::NoFace;
  PoseOut p;
  // The state machine's clock of "no frames" runs from when this frame was done with (a slow
  // acquisition frame is not a silence of the cameras).
  p.transition = m_states.onFrame({m.capture.deviceTimestampUs, r.valid, r.degraded, monotonicNs(),
                                   (r.degraded & track::kCalibrationSuspect) != 0});
  m_lastDeviceUs = m.capture.deviceTimestampUs;
  m_lastFrameNs = pairNs;
  p.pose.captureSequence = m_seq++;
  p.pose.deviceTimeUs = m.capture.deviceTimestampUs;
  p.pose.hostMonotonicNs = m.capture.hostTimestampNs;
  p.pose.hostWallNs = m.capture.hostTimestampNs + wallMinusMonotonicNs();
  // In FAULT nothing is vouched for: the pose may be right, but it is published as not valid.
  p.pose.valid = r.valid && m_states.state() != PipelineState::Fault;
  p.pose.status = statusFor(m_states.state(), r.degraded);
  p.pose.method = methodFor(m_config.method);
  p.pose.ref_T_head = r.ref_T_head;
  p.pose.covariance = r.covariance;
  p.pose.landmarkRmsPx = static_cast<float>(r.quality.reprojRmsPx);
  p.pose.icpRmsMm = static_cast<float>(r.quality.icpRmsMm);
  p.pose.inlierRatio = static_cast<float>(r.quality.inlierRatio);
  p.captureNs = pairNs;
  p.state = m_states.state();
  p.reason = m_states.reason();
  p.rigMm = static_cast<float>(r.rig.displacementMm);
  p.rigDeg = static_cast<float>(r.rig.rotationDeg);
  p.calibrationSuspect = r.rig.suspect;
  if (!m_out.tryPush(p)) m_publishDrops.fetch_add(1);
  m.frame.reset();
  if (s) s->frame.reset();
}

PoseStageCounters PoseStage::counters() const noexcept {
  return {m_skippedAcq.load(), m_skippedTrk.load(), m_publishDrops.load()};
}

}  // namespace nasion::firmware
