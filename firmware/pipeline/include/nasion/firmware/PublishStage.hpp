// The publish thread: each pose of the track thread out as a HeadPose on DDS, a DeviceStatus at
// 1 Hz and on every state change, a row of the pose CSV and the live status line; each pose is also
// handed to the gpio thread (the interlock and the pose at each TMS pulse) and recorded in the
// run's statistics. Nothing here allocates per pose.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>

#include "nasion/comms/Bus.hpp"
#include "nasion/firmware/RunStats.hpp"
#include "nasion/firmware/Stage.hpp"
#include "nasion/hal/camera/CaptureSource.hpp"

namespace nasion::firmware {

class CaptureStage;
class IgtlStage;
class PulseIoStage;
class UsbMonitorStage;

struct PublishStageConfig {
  bool liveView = false;          // a status line on stderr twice a second
  std::FILE* posesCsv = nullptr;  // the pose CSV (owned by the caller), or none
  IgtlStage* igtl = nullptr;      // each pose also offered to the OpenIGTLink server, or none
};

// What a DeviceStatus reports of the devices and the pulses.
struct StatusSources {
  const hal::CaptureSource* sources[2] = {nullptr, nullptr};
  const CaptureStage* captures[2] = {nullptr, nullptr};
  const PulseIoStage* pulses = nullptr;
  const UsbMonitorStage* usb = nullptr;  // live: the devices on USB; none for a replay
};

class PublishStage {
 public:
  using PoseHook = std::function<void(const comms::HeadPoseMsg&, PipelineState)>;

  PublishStage(PoseQueue& in, GpioQueue& gpio, comms::Publisher& publisher, RunStats& stats,
               const RunClock& clock, const StatusSources& status, const PublishStageConfig& config,
               PoseHook onPose = {})
      : m_in(in),
        m_gpio(gpio),
        m_publisher(publisher),
        m_stats(stats),
        m_clock(clock),
        m_status(status),
        m_config(config),
        m_onPose(std::move(onPose)) {}

  // Until the producer is done and the queue is empty.
  void run(const std::atomic<bool>& producerDone) noexcept;
  // One pose out (the thread body's step; tests call it directly).
  void publish(PoseOut& p) noexcept;

  Heartbeat& heartbeat() noexcept { return m_heartbeat; }
  bool done() const noexcept { return m_heartbeat.finished(); }
  // CLOCK_MONOTONIC when the first valid pose was published (0: none yet). From any thread.
  std::int64_t firstValidNs() const noexcept { return m_firstValidNs.load(); }

 private:
  void sendStatus(const PoseOut& p) noexcept;
  void publishStatus(PoseOut& p) noexcept;
  void writeCsv(const PoseOut& p, float latencyMs) noexcept;
  void showLive(const PoseOut& p, float latencyMs, std::size_t n, std::int64_t now) noexcept;

  PoseQueue& m_in;
  GpioQueue& m_gpio;
  comms::Publisher& m_publisher;
  RunStats& m_stats;
  const RunClock& m_clock;
  StatusSources m_status;
  PublishStageConfig m_config;
  PoseHook m_onPose;
  Heartbeat m_heartbeat;
  comms::DeviceStatusMsg m_statusMsg;
  std::int64_t m_lastShownNs = 0;
  // DeviceStatus's measured fields, over the window since the last 1 Hz status.
  struct StatusWindow {
    std::int64_t startNs = 0;  // 0: no window yet
    std::uint64_t captures[2] = {0, 0};
    double cpuS = 0;
    std::size_t latencies = 0;  // m_latencies when the window started
  } m_window;
  float m_fps[2] = {0, 0};
  std::array<float, 64> m_latencyMs{};  // the latest poses' latencies, a ring (2 s at 30 Hz)
  std::size_t m_latencies = 0;          // poses ever put in the ring
  std::atomic<std::int64_t> m_firstValidNs{0};
};

}  // namespace nasion::firmware
