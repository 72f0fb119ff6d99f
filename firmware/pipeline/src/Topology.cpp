#include "nasion/firmware/Topology.hpp"

namespace nasion::firmware {

namespace {
PublishStageConfig withIgtl(PublishStageConfig c, IgtlStage* igtl) {
  c.igtl = igtl->enabled() ? igtl : nullptr;
  return c;
}
RecordTap* tapOf(const TopologyParts& p, int device) {
  return p.record != nullptr ? &p.record->tap(device) : nullptr;
}
}  // namespace

Topology::Topology(const TopologyParts& p, const TopologyConfig& c, std::int64_t startNs)
    : clock(c.capture.fast, startNs),
      capture{{*p.sources[0], captureQueues[0], clock, c.capture, p.replayedTriggers, tapOf(p, 0)},
              {*p.sources[1], captureQueues[1], clock, c.capture, nullptr, tapOf(p, 1)}},
      pairing(captureQueues[0], captureQueues[1], capture[0].heartbeat(), capture[1].heartbeat(),
              c.pairing),
      pose(pairing, *p.track, *p.states, poses, stats, c.pose),
      igtl(p.igtl),
      publish(poses, gpioPoses, *p.publisher, stats, clock,
              {{p.sources[0], p.sources[1]},
               {&capture[0], &capture[1]},
               &pulseIo,
               p.usb != nullptr ? &usb : nullptr},
              withIgtl(c.publish, &igtl), c.onPose),
      pulseIo(*p.pulses, p.publisher, p.pulseLog, c.commands, c.beforePulseLogSync),
      gpio(gpioPoses, *p.triggers, p.lines, c.gpio, &pulseIo),
      usb(p.serials[0], p.serials[1]),
      watchdog(c.stallNs),
      m_parts(p) {
  gpio.watchCameras(p.sources[0], p.sources[1]);
  if (p.record != nullptr) pulseIo.recordPulsesTo(&p.record->pulses());
  if (p.syncLine != nullptr)
    m_sync = std::make_unique<SyncOutput>(*p.syncLine, p.syncTrain, *p.board);
  watchdog.watch(capture[0].heartbeat(), "capture.master stage stalled");
  watchdog.watch(capture[1].heartbeat(), "capture.sub stage stalled");
  watchdog.watch(pose.heartbeat(), "track stage stalled");
  watchdog.watch(publish.heartbeat(), "publish stage stalled");
  watchdog.watch(gpio.heartbeat(), kGpioStalled);
  watchdog.watch(pulseIo.heartbeat(), "pulse.io stage stalled (the pulse log's disk or DDS)");
  if (igtl.enabled()) watchdog.watch(igtl.heartbeat(), "igtl stage stalled");
}

Topology::~Topology() {
  requestStop();
  join();
}

void Topology::start() {
  const board::BoardSpec& b = *m_parts.board;
  const auto thread = [&](ThreadId id, std::function<void()> body) {
    m_threads[static_cast<std::size_t>(id)] = startThread(id, b, std::move(body));
  };
  thread(ThreadId::CaptureMaster, [this] { capture[0].run(m_stop); });
  thread(ThreadId::CaptureSubordinate, [this] { capture[1].run(m_stop); });
  thread(ThreadId::Track, [this] {
    pose.run(m_stop);
    m_trackDone.store(true);
  });
  thread(ThreadId::Publish, [this] {
    publish.run(m_trackDone);
    m_publishDone.store(true);
  });
  thread(ThreadId::Gpio, [this] {
    gpio.run(m_publishDone);
    m_gpioDone.store(true);
  });
  thread(ThreadId::PulseIo, [this] {
    pulseIo.run(m_gpioDone);
    m_pulseIoDone.store(true);
  });
  if (m_parts.record != nullptr) {
    // Not watched: a slow disk stops the recording, never the box. It ends after every producer.
    thread(ThreadId::Record, [this] {
      m_parts.record->run(
          [this] { return m_pulseIoDone.load() && capture[0].done() && capture[1].done(); });
    });
  }
  if (m_parts.usb != nullptr) thread(ThreadId::Usb, [this] { usb.run(*m_parts.usb, m_stop); });
  if (igtl.enabled()) thread(ThreadId::Igtl, [this] { igtl.run(m_publishDone); });
  if (m_sync) m_sync->start();  // ThreadId::SyncOut, started by SyncOutput itself
  watchdog.start(monotonicNs());
}

void Topology::join() {
  for (std::thread& t : m_threads) {
    if (t.joinable()) t.join();
  }
  if (m_sync) m_sync->stop();
}

}  // namespace nasion::firmware
