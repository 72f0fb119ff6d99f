#include "nasion/firmware/PublishStage.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "nasion/firmware/CaptureStage.hpp"
#include "nasion/firmware/IgtlStage.hpp"
#include "nasion/firmware/TriggerStage.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"

namespace nasion::firmware {

void sdNotify(const char* message) noexcept {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (path == nullptr || path[0] == '\0') return;
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path, sizeof addr.sun_path - 1);
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';  // abstract namespace
  (void)::sendto(fd, message, std::strlen(message), 0, reinterpret_cast<sockaddr*>(&addr),
                 sizeof addr);
  ::close(fd);
}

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

void PublishStage::publish(PoseOut& p) noexcept {
  p.pose.latencyMs = static_cast<float>(monotonicNs() - p.captureNs) * 1e-6f;
  (void)m_publisher.publish(p.pose);
  const std::int64_t now = monotonicNs();
  const float lat = static_cast<float>(now - p.captureNs) * 1e-6f;
  const std::size_t n =
      m_stats.recordPublished(lat, {p.pose.deviceTimeUs, p.pose.valid, p.pose.ref_T_head, {}});
  GpioPose g{p.pose.deviceTimeUs,
             m_clock.hostNs(p.pose.deviceTimeUs, p.pose.deviceTimeUs, p.pose.hostMonotonicNs),
             p.pose.ref_T_head, p.pose.valid, p.state};
  (void)m_gpio.tryPush(g);
  if (m_config.igtl != nullptr) m_config.igtl->offer(p.pose, p.state, p.transition, p.reason);
  if (m_onPose) m_onPose(p.pose, p.state);
  if (p.transition) {
    sendStatus(p);
    std::fprintf(stderr, "%s[state] %s%s%s\n", m_config.liveView ? "\n" : "",
                 comms::toString(p.state), p.reason[0] ? ": " : "", p.reason);
  }
  writeCsv(p, lat);
  if (now - m_lastWatchdogNs > 1'000'000'000) {
    sdNotify("WATCHDOG=1");
    m_lastWatchdogNs = now;
  }
  showLive(p, lat, n, now);
}

void PublishStage::sendStatus(const PoseOut& p) noexcept {
  comms::DeviceStatusMsg& s = m_statusMsg;
  s.deviceTimeUs = p.pose.deviceTimeUs;
  s.state = p.state;
  comms::setText(s.reason, p.reason);
  s.posesPublished = m_stats.poses();
  s.triggersPublished = m_status.triggers ? m_status.triggers->counters().published : 0;
  for (int d = 0; d < 2; ++d) {
    const hal::CaptureSource* src = m_status.sources[d];
    if (src == nullptr) continue;
    comms::setText(s.cameras[d].serial, src->info().device.serial.c_str());
    s.cameras[d].role = d == 0 ? comms::CameraRole::Master : comms::CameraRole::Subordinate;
    s.cameras[d].connected = true;
    s.cameras[d].fps = static_cast<float>(src->info().config.fps);
    const hal::SourceCounters c = src->counters();
    s.cameras[d].drops =
        (m_status.captures[d] ? m_status.captures[d]->drops() : 0) + c.dropped + c.timestampGaps;
  }
  s.sync = comms::SyncState::Ok;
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
