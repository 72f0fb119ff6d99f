#include "nasion/firmware/IgtlStage.hpp"

#include <cstdio>
#include <ctime>

namespace nasion::firmware {

std::int64_t wallNs() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t IgtlStage::captureWallNs(const comms::HeadPoseMsg& pose, std::int64_t monoNow,
                                      std::int64_t wallNow) noexcept {
  if (pose.hostWallNs != 0) return pose.hostWallNs;
  return wallNow - (monoNow - pose.hostMonotonicNs);
}

void IgtlStage::offer(const comms::HeadPoseMsg& pose, PipelineState state, bool transition,
                      const char* reason) noexcept {
  if (m_server == nullptr) return;
  comms::IgtlPose p;
  p.wallNs = captureWallNs(pose, monotonicNs(), wallNs());
  p.ref_T_head = pose.ref_T_head;
  p.valid = pose.valid;
  p.stateChanged = transition;
  p.stateCode = static_cast<std::int32_t>(state);
  std::snprintf(p.status, sizeof p.status, "%s", comms::toString(pose.status));
  std::snprintf(p.state, sizeof p.state, "%s", comms::toString(state));
  std::snprintf(p.reason, sizeof p.reason, "%s", reason != nullptr ? reason : "");
  if (!m_queue.tryPush(p)) {
    m_drops.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  m_server->wake();
}

void IgtlStage::step(int timeoutMs) noexcept {
  comms::IgtlPose p;
  while (m_queue.pop(p)) m_server->send(p);
  m_server->poll(timeoutMs);
  while (m_queue.pop(p)) m_server->send(p);
}

void IgtlStage::run(const std::atomic<bool>& producerDone) noexcept {
  if (m_server == nullptr) return;
  while (!(producerDone.load() && m_queue.size() == 0)) {
    m_heartbeat.beat();
    step(50);  // woken at once by offer(); 50 ms keeps the heartbeat going when idle
  }
  m_server->shutdown(wallNs());
  m_heartbeat.finish();
}

}  // namespace nasion::firmware
