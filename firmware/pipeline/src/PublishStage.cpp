#include "nasion/firmware/PublishStage.hpp"

#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "nasion/firmware/CaptureStage.hpp"
#include "nasion/firmware/IgtlStage.hpp"
#include "nasion/firmware/PulseIoStage.hpp"
#include "nasion/firmware/UsbMonitorStage.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"

namespace nasion::firmware {

namespace {
// The sync cable from the jacks where the devices report them (live): the master needs a cable
// in Sync Out, the subordinate in Sync In; then frames from both mean the pair runs on the
// master's pulses; a cable elsewhere (e.g. the two swapped) is ROLES_WRONG. A recording has no
// jacks: delivery alone says it.
comms::SyncState syncState(const comms::CameraStatusMsg (&cams)[2], const bool (&delivering)[2]) {
  if (cams[0].syncJacksKnown && cams[1].syncJacksKnown) {
    const bool any =
        cams[0].syncInCable || cams[0].syncOutCable || cams[1].syncInCable || cams[1].syncOutCable;
    if (!any) return comms::SyncState::NoCable;
    if (!cams[0].syncOutCable || !cams[1].syncInCable) return comms::SyncState::RolesWrong;
  }
  return delivering[0] && delivering[1] ? comms::SyncState::Ok : comms::SyncState::Unknown;
}
}  // namespace

void PublishStage::run(const std::atomic<bool>& producerDone) noexcept {
  PoseOut p;
  while (true) {
    m_heartbeat.beat();
    if (m_in.pop(p)) {
      publish(p);
      continue;
    }
    if (producerDone.load() && m_in.size() == 0) break;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  m_heartbeat.finish();
}

void PublishStage::publishStatus(PoseOut& p) noexcept {
  // No image behind it: no HeadPose, no CSV row, no statistics; the interlock hears "not valid".
  GpioPose g{
      p.pose.deviceTimeUs, p.captureNs, p.captureNs, p.pose.ref_T_head, false, p.state, true};
  (void)m_gpio.tryPush(g);
  sendStatus(p);
  std::fprintf(stderr, "%s[state] %s%s%s\n", m_config.liveView ? "\n" : "",
               comms::toString(p.state), p.reason[0] ? ": " : "", p.reason);
}

void PublishStage::publish(PoseOut& p) noexcept {
  if (p.statusOnly) {
    publishStatus(p);
    return;
  }
  p.pose.latencyMs = static_cast<float>(monotonicNs() - p.captureNs) * 1e-6f;
  (void)m_publisher.publish(p.pose);
  const std::int64_t now = monotonicNs();
  if (p.pose.valid && m_firstValidNs.load() == 0) m_firstValidNs.store(now);
  const float lat = static_cast<float>(now - p.captureNs) * 1e-6f;
  const std::size_t n =
      m_stats.recordPublished(lat, {p.pose.deviceTimeUs, p.pose.valid, p.pose.ref_T_head, {}});
  GpioPose g{p.pose.deviceTimeUs,
             m_clock.hostNs(p.pose.deviceTimeUs, p.pose.deviceTimeUs, p.pose.hostMonotonicNs),
             p.pose.hostMonotonicNs,
             p.pose.ref_T_head,
             p.pose.valid,
             p.state};
  (void)m_gpio.tryPush(g);
  if (m_config.igtl != nullptr) m_config.igtl->offer(p.pose, p.state, p.transition, p.reason);
  if (m_onPose) m_onPose(p.pose, p.state);
  m_latencyMs[m_latencies++ % m_latencyMs.size()] = lat;
  if (!p.transition && now - m_window.startNs >= 1'000'000'000) sendStatus(p);  // 1 Hz
  if (p.transition) {
    sendStatus(p);
    std::fprintf(stderr, "%s[state] %s%s%s\n", m_config.liveView ? "\n" : "",
                 comms::toString(p.state), p.reason[0] ? ": " : "", p.reason);
  }
  writeCsv(p, lat);
  showLive(p, lat, n, now);
}

void PublishStage::sendStatus(const PoseOut& p) noexcept {
  comms::DeviceStatusMsg& s = m_statusMsg;
  s.deviceTimeUs = p.pose.deviceTimeUs;
  s.state = p.state;
  comms::setText(s.reason, p.reason);
  s.posesPublished = m_stats.poses();
  s.triggersPublished = m_status.pulses ? m_status.pulses->counters().published : 0;
  if (!p.statusOnly) {  // the rig check's newest state (a status without a frame keeps it)
    s.rigDisagreementMm = p.rigMm;
    s.rigDisagreementDeg = p.rigDeg;
    s.calibrationSuspect = p.calibrationSuspect;
  }
  // A window of at least a second closes: fps, CPU and latency are measured over it. A status
  // sent on a transition inside a window repeats the last measurements.
  const std::int64_t now = monotonicNs();
  const bool first = m_window.startNs == 0;
  const bool closes = now - m_window.startNs >= 1'000'000'000;
  const double dtS = static_cast<double>(now - m_window.startNs) * 1e-9;
  std::uint64_t captures[2] = {0, 0};
  for (int d = 0; d < 2; ++d)
    if (m_status.sources[d] != nullptr) captures[d] = m_status.sources[d]->counters().captures;
  if (closes) {
    const double cpu = cpuSeconds();
    if (!first) {
      for (int d = 0; d < 2; ++d)
        m_fps[d] =
            static_cast<float>(static_cast<double>(captures[d] - m_window.captures[d]) / dtS);
      s.cpuPercent = static_cast<float>(100.0 * (cpu - m_window.cpuS) / dtS);
      // Tracker latency (capture -> published) of the window's poses, at most the ring's.
      std::array<float, 64> lat{};
      const std::size_t k = std::min(m_latencies - m_window.latencies, m_latencyMs.size());
      for (std::size_t i = 0; i < k; ++i)
        lat[i] = m_latencyMs[(m_latencies - 1 - i) % m_latencyMs.size()];
      if (k > 0) {
        const auto at = [&](double q) {
          const auto idx = static_cast<std::ptrdiff_t>(std::lround(q * static_cast<double>(k - 1)));
          std::nth_element(lat.begin(), lat.begin() + idx,
                           lat.begin() + static_cast<std::ptrdiff_t>(k));
          return lat[static_cast<std::size_t>(idx)];
        };
        s.latencyP50Ms = at(0.50);
        s.latencyP99Ms = at(0.99);
      }
    }
    m_window = {now, {captures[0], captures[1]}, cpu, m_latencies};
  }
  bool delivering[2] = {false, false};
  const char* lostRole = nullptr;
  const char* lostSerial = "";
  for (int d = 0; d < 2; ++d) {
    const hal::CaptureSource* src = m_status.sources[d];
    if (src == nullptr) continue;
    comms::CameraStatusMsg& cam = s.cameras[d];
    const hal::SourceInfo& info = src->info();
    comms::setText(cam.serial, info.device.serial.c_str());
    comms::setText(cam.colorFirmware, info.device.colorFirmware.c_str());
    comms::setText(cam.depthFirmware, info.device.depthFirmware.c_str());
    cam.role = d == 0 ? comms::CameraRole::Master : comms::CameraRole::Subordinate;
    const hal::SourceHealth h = src->health();
    const hal::SyncJacks& jacks = h.syncJacks.known ? h.syncJacks : info.syncJacks;
    cam.syncJacksKnown = jacks.known;
    cam.syncInCable = jacks.in;
    cam.syncOutCable = jacks.out;
    cam.losses = static_cast<std::uint32_t>(h.losses);
    cam.reopens = static_cast<std::uint32_t>(h.reopens);
    cam.temperatureC = h.temperatureC;
    // Connected: the source has its device (a live one lost is not, until reopened) and it
    // delivered in the last window (or, before the first, at all), or it is on USB. The link
    // speed comes from USB (none for a replay).
    delivering[d] = m_fps[d] > 0.0f ||
                    (first ? captures[d] > 0 : !closes && captures[d] > m_window.captures[d]);
    bool connected = delivering[d];
    cam.usbSpeedMbps = 0;
    if (m_status.usb != nullptr) {
      const UsbLink l = m_status.usb->link(d);
      connected = connected || l.connected;
      cam.usbSpeedMbps = static_cast<std::uint16_t>(l.connected ? (l.superSpeed ? 5000 : 480) : 0);
    }
    cam.connected = connected && h.connected;
    if (!h.connected && lostRole == nullptr) {
      lostRole = d == 0 ? "master" : "subordinate";
      lostSerial = cam.serial;
    }
    cam.fps = m_fps[d];
    const hal::SourceCounters c = src->counters();
    cam.drops =
        (m_status.captures[d] ? m_status.captures[d]->drops() : 0) + c.dropped + c.timestampGaps;
  }
  s.sync = syncState(s.cameras, delivering);
  // Which camera is away says more than the state's reason.
  if (lostRole != nullptr) {
    char why[sizeof s.reason];
    std::snprintf(why, sizeof why, "%s %s lost (unplugged or failing); reopening", lostRole,
                  lostSerial);
    comms::setText(s.reason, why);
  }
  (void)m_publisher.publish(s);
}

void PublishStage::writeCsv(const PoseOut& p, float latencyMs) noexcept {
  if (m_config.posesCsv == nullptr) return;
  char row[320];
  core::PoseRow pr;
  pr.tUs = p.pose.deviceTimeUs;
  pr.seq = p.pose.captureSequence;
  pr.valid = p.pose.valid;
  comms::setText(pr.status, comms::toString(p.pose.status));
  pr.ref_T_head = p.pose.ref_T_head;
  std::size_t len = core::formatPoseRow(pr, row, sizeof row);
  len += static_cast<std::size_t>(std::snprintf(row + len, sizeof row - len, ",%s,%.3f\n",
                                                comms::toString(p.state),
                                                static_cast<double>(latencyMs)));
  std::fwrite(row, 1, len, m_config.posesCsv);
}

void PublishStage::showLive(const PoseOut& p, float latencyMs, std::size_t n,
                            std::int64_t now) noexcept {
  if (!m_config.liveView || now - m_lastShownNs <= 500'000'000) return;
  m_lastShownNs = now;
  const double el = static_cast<double>(now - m_clock.startNs()) * 1e-9;
  const auto t = p.pose.ref_T_head.translation();
  std::fprintf(stderr,
               "\r  %6.1f s  %5.1f poses/s  %-22s valid %5.1f %%  latency %5.1f ms  t=(%.1f, "
               "%.1f, %.1f) mm   ",
               el, static_cast<double>(n + 1) / std::max(1e-3, el), comms::toString(p.pose.status),
               100.0 * static_cast<double>(m_stats.valid()) / static_cast<double>(n + 1),
               static_cast<double>(latencyMs), t.x(), t.y(), t.z());
}

}  // namespace nasion::firmware
