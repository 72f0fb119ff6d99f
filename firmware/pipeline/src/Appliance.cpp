#include "nasion/firmware/Appliance.hpp"

#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <thread>
#include <vector>

#include "nasion/board/Board.hpp"
#include "nasion/comms/Bus.hpp"
#include "nasion/firmware/SpscQueue.hpp"
#include "nasion/firmware/StateMachine.hpp"
#include "nasion/firmware/Threads.hpp"
#include "nasion/firmware/TrackStage.hpp"
#include "nasion/firmware/TriggerStage.hpp"
#include "nasion/hal/camera/TriggerTrack.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/hal/clock/ClockMapper.hpp"
#include "nasion/hal/gpio/Interlock.hpp"
#include "nasion/hal/gpio/Sim.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::firmware {

namespace {

std::int64_t nowNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double cpuSeconds() noexcept {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

// systemd's notification protocol (sd_notify without libsystemd): a datagram to $NOTIFY_SOCKET.
void sdNotify(const char* msg) noexcept {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (path == nullptr || path[0] == '\0') return;
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path, sizeof addr.sun_path - 1);
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';  // abstract namespace
  (void)::sendto(fd, msg, std::strlen(msg), 0, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  ::close(fd);
}

struct Published {
  comms::HeadPoseMsg pose;
  std::int64_t captureNs = 0;  // when the capture pair was complete
  PipelineState state = PipelineState::Boot;
  bool transition = false;
  const char* reason = "";
};

// What the gpio thread needs of each pose.
struct GpioPose {
  std::int64_t deviceUs = 0, hostNs = 0;
  core::Se3 pose;
  bool valid = false;
  PipelineState state = PipelineState::Boot;
};

comms::TrackingStatus statusFor(PipelineState s, std::uint8_t degraded) noexcept {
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

hal::gpio::LedState ledFor(PipelineState s) noexcept {
  switch (s) {
    case PipelineState::Tracking:
      return hal::gpio::LedState::Tracking;
    case PipelineState::Degraded:
    case PipelineState::Coasting:
      return hal::gpio::LedState::Degraded;
    case PipelineState::Fault:
      return hal::gpio::LedState::Fault;
    default:
      return hal::gpio::LedState::Lost;
  }
}

std::string orDefault(const std::string& v, std::string_view d) {
  return v.empty() ? std::string(d) : v;
}

}  // namespace

core::Expected<ApplianceReport> runAppliance(const ApplianceConfig& cfg,
                                             const ApplianceHooks& hooks) {
  if (core::Status s = validate(cfg); !s.ok()) return s.error();
  const board::BoardSpec& board = *board::findBoard(cfg.board);
  if (cfg.input.replayDir.empty()) {
    return core::makeError(cfg.source +
                           ": live devices need the Azure Kinect SDK (libk4a), which is not on "
                           "this machine; replay a recording with 'source.replay'");
  }
  const std::string& dir = cfg.input.replayDir;
  std::atomic<bool> localStop{false};
  std::atomic<bool>& stop = hooks.stop != nullptr ? *hooks.stop : localStop;
  StateMachine sm(cfg.state);

  // BOOT: configuration and every allocation.
  auto rig = core::loadRig(orDefault(cfg.rigPath, dir + "/rig.json"));
  if (!rig.ok()) return rig.error();
  auto phm = phm::loadPhm(orDefault(cfg.phmPath, dir + "/subject.phm"));
  if (!phm.ok()) return phm.error();
  hal::RecordedSourceOptions so;
  so.poolDepth = 12;  // 8 queued (a detection frame's worth at 30 Hz), 2 being paired, 2 spare
  const std::string paths[2] = {dir + "/master.mkv", dir + "/subordinate.mkv"};
  std::unique_ptr<hal::RecordedSource> sources[2];
  core::DeviceCalibration cal[2];
  for (int d = 0; d < 2; ++d) {
    auto s = hal::RecordedSource::open(paths[d], so);
    if (!s.ok()) return s.error();
    sources[d] = std::move(s.value());
    auto c = core::parseK4aCalibration(sources[d]->info().calibrationJson, paths[d]);
    if (!c.ok()) return c.error();
    cal[d] = c.value();
  }
  sm.devicesFound();
  hal::RecordedSource* src[2] = {sources[0].get(), sources[1].get()};
  const hal::DeviceConfig& mc = src[0]->info().config;
  const std::int64_t framePeriodUs = hal::framePeriodUs(mc.fps);
  auto det = landmarks::Detector::create(landmarks::kDefaultModel,
                                         cfg.blazeFace ? landmarks::defaultBlazeFaceModel() : "");
  if (!det.ok()) return det.error();
  TrackStage stage(cfg.tracker, rigViews(cal, *rig, mc.colorResolution, mc.depthMode), *phm,
                   *det.value());
  comms::DdsConfig dc;
  dc.domainId = cfg.ddsDomain;
  dc.cycloneConfig = "file://" + orDefault(cfg.ddsProfile, std::string(NASION_BOARD_DIR "/") +
                                                               std::string(board.ddsProfile));
  dc.fps = mc.fps;
  auto pub = comms::Publisher::create(dc);
  if (!pub.ok()) return pub.error();

  // GPIO: the trigger input, the interlock and LED outputs.
  std::unique_ptr<hal::gpio::Backend> ownedGpio;
  hal::gpio::Backend* gpio = hooks.gpio;
  std::unique_ptr<hal::gpio::InputLine> trigIn;
  std::unique_ptr<hal::gpio::OutputLine> interlockOut, ledOut;
  hal::gpio::SimInput* simTrigger = nullptr;
  const std::string trigName = orDefault(cfg.gpio.triggerLine, board.triggerLine);
  const std::string ilName = orDefault(cfg.gpio.interlockLine, board.interlockLine);
  const std::string ledName = orDefault(cfg.gpio.ledLine, board.ledLine);
  if (cfg.gpio.backend != GpioBackendKind::None) {
    if (gpio == nullptr) {
      if (cfg.gpio.backend == GpioBackendKind::Sim) {
        ownedGpio = std::make_unique<hal::gpio::SimBackend>(
            std::vector<std::string>{trigName, ilName, ledName});
      } else {
        auto b = hal::gpio::openLibgpiod(orDefault(cfg.gpio.chip, board.gpioChip));
        if (!b.ok()) return b.error();
        ownedGpio = std::move(b.value());
      }
      gpio = ownedGpio.get();
    }
    auto in = gpio->requestInput(trigName, cfg.gpio.trigger.edge);
    if (!in.ok()) return in.error();
    trigIn = std::move(in.value());
    auto il = gpio->requestOutput(ilName);
    if (!il.ok()) return il.error();
    interlockOut = std::move(il.value());
    auto led = gpio->requestOutput(ledName);
    if (!led.ok()) return led.error();
    ledOut = std::move(led.value());
    if (auto* sim = dynamic_cast<hal::gpio::SimBackend*>(gpio)) simTrigger = sim->input(trigName);
  }
  std::unique_ptr<hal::gpio::PulseLog> pulseLog;
  if (!cfg.gpio.pulseLog.empty()) {
    auto l = hal::gpio::PulseLog::open(cfg.gpio.pulseLog);
    if (!l.ok()) return l.error();
    pulseLog = std::move(l.value());
  }
  TriggerStage triggers(cfg.gpio.trigger, framePeriodUs, pub->get(), pulseLog.get());
  hal::gpio::InterlockConfig ic = cfg.gpio.interlock;
  ic.framePeriodNs = framePeriodUs * 1500;  // 1.5 frame periods: arrival jitter is not a loss

  std::FILE* csv = cfg.posesCsv.empty() ? nullptr : std::fopen(cfg.posesCsv.c_str(), "w");
  if (!cfg.posesCsv.empty() && csv == nullptr)
    return core::makeError(cfg.posesCsv + ": cannot create");
  if (csv) std::fprintf(csv, "%s,state,latency_ms\n", core::kPoseCsvHeader);
  constexpr std::size_t kMaxFrames = 1 << 18;
  std::vector<float> latencies(kMaxFrames);
  std::vector<eval::Sample> collected(kMaxFrames);  // for the summary's accuracy (sized now)
  std::vector<float> stageMs[3];                    // decode, track, pair complete -> tracked
  for (auto& v : stageMs) v.resize(kMaxFrames);
  SpscQueue<hal::PooledCapture, 8> qCapture[2];
  SpscQueue<Published, 16> qPublish;
  SpscQueue<GpioPose, 64> qGpio;
  std::atomic<bool> captureDone[2] = {false, false};
  std::atomic<bool> trackDone{false}, publishDone{false}, gpioDone{false}, faulted{false};
  constexpr int kStages = 4;  // capture (both), track, publish, gpio
  std::atomic<std::int64_t> heartbeat[kStages] = {0, 0, 0, 0};
  std::atomic<std::uint64_t> captureDrops[2] = {0, 0}, skippedAcq{0}, skippedTrk{0},
                             publishDrops{0}, alone{0};
  std::atomic<std::uint64_t> ilRises{0};
  std::atomic<std::int64_t> ilHighNs{0};
  sm.devicesReady();
  const std::int64_t startNs = nowNs();
  const double cpu0 = cpuSeconds();
  std::atomic<std::int64_t> deviceT0{-1};
  ApplianceReport report;
  // The host time the gpio thread's clock mapping learns for a capture, and at which a replayed
  // trigger edge is put on the simulated line. Paced, that is the real arrival time (a live box
  // sees the same); as fast as possible, arrivals say nothing about device time, so both use the
  // recording's own clock, laid on the host clock from the start.
  const auto replayClockNs = [&](std::int64_t deviceUs, const hal::Capture& c) {
    return cfg.input.fast ? startNs + (deviceUs - deviceT0.load()) * 1000
                          : c.hostTimestampNs + (deviceUs - c.deviceTimestampUs) * 1000;
  };

  // Each thread where the board puts it (its CPU and priority; the names and order are firmware's).
  std::array<ThreadSpec, kThreads.size()> placement{};
  for (std::size_t i = 0; i < kThreads.size(); ++i)
    placement[i] = {kThreads[i].name, board.threads[i].priority, board.threads[i].cpu};
  const auto place = [&](ThreadId id) { return &placement[static_cast<std::size_t>(id)]; };
  std::vector<std::thread> threads;
  threads.reserve(kThreads.size());
  for (int d = 0; d < 2; ++d) {
    threads.push_back(startThread(
        d == 0 ? ThreadId::CaptureMaster : ThreadId::CaptureSubordinate,
        [&, d] {
          // A replay's file reading and copying stand in for a live device's USB transfers, which
          // cost the host little CPU; at the live capture priority they would preempt the
          // tracker, so a replay's capture threads run at normal priority.
          const sched_param normal{};
          (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
          hal::PooledCapture pc;
          hal::DataEvent ev[8];
          while (!stop.load()) {
            heartbeat[0].store(nowNs());
            const hal::ReadStatus st = src[d]->next(pc);
            if (st == hal::ReadStatus::Corrupt) continue;  // skipped and counted by the source
            if (st == hal::ReadStatus::PoolExhausted) {
              captureDrops[d].fetch_add(1);
              continue;
            }
            if (st != hal::ReadStatus::Ok) break;
            const std::int64_t t = pc.capture.deviceTimestampUs;
            std::int64_t t0 = deviceT0.load();
            if (t0 < 0) {
              deviceT0.compare_exchange_strong(t0, t);
              t0 = deviceT0.load();
            }
            if (cfg.input.durationS > 0 && static_cast<double>(t - t0) * 1e-6 > cfg.input.durationS)
              break;
            if (!cfg.input.fast) {
              // The recorded timing: device time since the first capture, on the host clock.
              const std::int64_t due = startNs + (t - t0) * 1000;
              while (!stop.load() && nowNs() < due) {
                const timespec ts{0, std::min<long>(2'000'000, static_cast<long>(due - nowNs()))};
                nanosleep(&ts, nullptr);
              }
            }
            pc.capture.hostTimestampNs = nowNs();
            if (d == 0) {
              // The recording's TMS_TRIGGER track drives the simulated trigger line, each edge at
              // its device time mapped to the host clock through this capture.
              const std::size_t n = src[d]->drainEvents(ev);
              for (std::size_t i = 0; i < n; ++i) {
                hal::TriggerRecord r;
                if (simTrigger != nullptr && decodeTrigger({ev[i].payload, ev[i].size}, r)) {
                  simTrigger->inject(
                      {replayClockNs(ev[i].deviceTimestampUs, pc.capture), r.edge == 1});
                }
              }
            }
            if (cfg.input.fast) {
              while (!stop.load() && !qCapture[d].tryPush(pc)) {
                heartbeat[0].store(nowNs());  // waiting for the tracker is not a stall
                std::this_thread::sleep_for(std::chrono::microseconds(300));
              }
            } else if (!qCapture[d].tryPush(pc)) {
              captureDrops[d].fetch_add(1);  // the tracker is behind: latency wins
            }
          }
          captureDone[d].store(true);
        },
        place(d == 0 ? ThreadId::CaptureMaster : ThreadId::CaptureSubordinate)));
  }

  threads.push_back(startThread(
      ThreadId::Track,
      [&] {
        hal::PooledCapture pm, ps, in;
        bool haveM = false, haveS = false;
        const std::int64_t delay = src[1]->info().config.subordinateDelayOffMasterUs;
        const std::int64_t tol = framePeriodUs / 2;
        std::uint64_t seq = 0;
        bool detected = false;  // the last frame ran the face detector (acquisition)
        const auto process = [&](hal::PooledCapture& m, hal::PooledCapture* s) {
          StageTimes times;
          // Latency runs from when the pair was complete (the later of its two captures): the
          // tracker cannot start before both images exist.
          const std::int64_t pairNs =
              s ? std::max(m.capture.hostTimestampNs, s->capture.hostTimestampNs)
                : m.capture.hostTimestampNs;
          const track::TrackResult r = stage.process(&m.capture, s ? &s->capture : nullptr, &times);
          if (seq < kMaxFrames) {
            stageMs[0][seq] = static_cast<float>(times.decodeMs);
            stageMs[1][seq] = static_cast<float>(times.trackMs);
            stageMs[2][seq] = static_cast<float>(nowNs() - pairNs) * 1e-6f;
          }
          detected = r.outcome == track::Outcome::Acquired || r.outcome == track::Outcome::NoFace;
          Published p;
          const bool changed = sm.onFrame({m.capture.deviceTimestampUs, r.valid, r.degraded});
          p.pose.captureSequence = seq++;
          p.pose.deviceTimeUs = m.capture.deviceTimestampUs;
          p.pose.hostMonotonicNs = m.capture.hostTimestampNs;
          p.pose.valid = r.valid;
          p.pose.status = statusFor(sm.state(), r.degraded);
          p.pose.method = methodFor(cfg.tracker.method);
          p.pose.ref_T_head = r.ref_T_head;
          p.pose.covariance = r.covariance;
          p.pose.landmarkRmsPx = static_cast<float>(r.quality.reprojRmsPx);
          p.pose.icpRmsMm = static_cast<float>(r.quality.icpRmsMm);
          p.pose.inlierRatio = static_cast<float>(r.quality.inlierRatio);
          p.captureNs = pairNs;
          p.state = sm.state();
          p.transition = changed;
          p.reason = sm.reason();
          if (!qPublish.tryPush(p)) publishDrops.fetch_add(1);
          m.frame.reset();
          if (s) s->frame.reset();
        };
        const auto skip = [&](hal::PooledCapture& m) {
          // Pairs that queued up behind a detection frame are the acquisition's cost (there was no
          // pose to be late); any other skip is a steady-state drop.
          (detected ? skippedAcq : skippedTrk).fetch_add(1);
          m.frame.reset();
        };
        while (!stop.load()) {
          if (hooks.stallTrackAfter == 0 || seq < hooks.stallTrackAfter)
            heartbeat[1].store(nowNs());
          bool got = false;
          if (cfg.input.fast) {
            // As fast as possible: every capture, strictly in pairs.
            if (!haveM && qCapture[0].pop(in)) {
              pm = std::move(in);
              haveM = got = true;
            }
            if (!haveS && qCapture[1].pop(in)) {
              ps = std::move(in);
              haveS = got = true;
            }
            if (haveM && haveS &&
                ps.capture.deviceTimestampUs < pm.capture.deviceTimestampUs + delay - tol) {
              ps.frame.reset();
              haveS = false;
            }
            if (haveM && !haveS && captureDone[1].load() && qCapture[1].size() == 0) {
              alone.fetch_add(1);
              process(pm, nullptr);
              haveM = false;
            }
          } else {
            // The newest master: older ones still queued are skipped (latency wins over
            // completeness).
            while (qCapture[0].pop(in)) {
              got = true;
              if (haveM) {
                // A master whose partner never came before the next master: alone (degraded),
                // unless we are behind (more queued), then skipped.
                if (qCapture[0].size() > 0) {
                  skip(pm);
                } else {
                  alone.fetch_add(1);
                  process(pm, nullptr);
                }
              }
              pm = std::move(in);
              haveM = true;
            }
            while (qCapture[1].pop(in)) {
              got = true;
              ps = std::move(in);
              haveS = true;
              if (haveM &&
                  ps.capture.deviceTimestampUs < pm.capture.deviceTimestampUs + delay - tol) {
                ps.frame.reset();  // older than the master waiting: its partner was skipped
                haveS = false;
              }
            }
          }
          if (haveM && haveS) {
            const std::int64_t skew =
                ps.capture.deviceTimestampUs - (pm.capture.deviceTimestampUs + delay);
            if (std::abs(skew) <= tol) {
              process(pm, &ps);
              haveM = haveS = false;
            } else if (skew > tol) {
              alone.fetch_add(1);  // the subordinate is ahead: this master has no partner
              process(pm, nullptr);
              haveM = false;
            }
          }
          const bool ended = captureDone[0].load() && captureDone[1].load() &&
                             qCapture[0].size() == 0 && qCapture[1].size() == 0;
          if (ended) {
            if (haveM) process(pm, nullptr);
            break;
          }
          if (!got) {
            // A master waiting more than two frame periods for its partner goes alone.
            if (!cfg.input.fast && haveM &&
                nowNs() - pm.capture.hostTimestampNs > 2 * framePeriodUs * 1000) {
              alone.fetch_add(1);
              process(pm, nullptr);
              haveM = false;
            }
            std::this_thread::sleep_for(std::chrono::microseconds(200));
          }
        }
        trackDone.store(true);
      },
      place(ThreadId::Track)));

  std::atomic<std::size_t> frames{0}, valid{0};
  threads.push_back(startThread(
      ThreadId::Publish,
      [&] {
        Published p;
        comms::DeviceStatusMsg status;
        char row[320];
        std::int64_t lastShown = 0, lastWatchdog = 0;
        const auto sendStatus = [&](const Published& q) {
          status.deviceTimeUs = q.pose.deviceTimeUs;
          status.state = q.state;
          comms::setText(status.reason, q.reason);
          status.posesPublished = frames.load();
          status.triggersPublished = triggers.counters().published;
          for (int d = 0; d < 2; ++d) {
            comms::setText(status.cameras[d].serial, src[d]->info().device.serial.c_str());
            status.cameras[d].role =
                d == 0 ? comms::CameraRole::Master : comms::CameraRole::Subordinate;
            status.cameras[d].connected = true;
            status.cameras[d].fps = static_cast<float>(mc.fps);
            status.cameras[d].drops = captureDrops[d].load() + src[d]->counters().dropped +
                                      src[d]->counters().timestampGaps;
          }
          status.sync = comms::SyncState::Ok;
          (void)(*pub)->publish(status);
        };
        while (true) {
          heartbeat[2].store(nowNs());
          if (!qPublish.pop(p)) {
            if (trackDone.load() && qPublish.size() == 0) break;
            std::this_thread::sleep_for(std::chrono::microseconds(200));
            continue;
          }
          p.pose.latencyMs = static_cast<float>(nowNs() - p.captureNs) * 1e-6f;
          (void)(*pub)->publish(p.pose);
          const std::int64_t now = nowNs();
          const float lat = static_cast<float>(now - p.captureNs) * 1e-6f;
          const std::size_t n = frames.load();
          if (n < kMaxFrames) {
            latencies[n] = lat;
            collected[n] = {p.pose.deviceTimeUs, p.pose.valid, p.pose.ref_T_head, {}};
          }
          frames.store(n + 1);
          if (p.pose.valid) valid.fetch_add(1);
          GpioPose g{p.pose.deviceTimeUs,
                     cfg.input.fast ? startNs + (p.pose.deviceTimeUs - deviceT0.load()) * 1000
                                    : p.pose.hostMonotonicNs,
                     p.pose.ref_T_head, p.pose.valid, p.state};
          (void)qGpio.tryPush(g);  // 64 deep; the gpio thread drains it every millisecond
          if (hooks.onPose) hooks.onPose(p.pose, p.state);
          if (p.transition) {
            sendStatus(p);
            std::fprintf(stderr, "%s[state] %s%s%s\n", cfg.liveView ? "\n" : "",
                         comms::toString(p.state), p.reason[0] ? ": " : "", p.reason);
          }
          if (csv) {
            core::PoseRow pr;
            pr.tUs = p.pose.deviceTimeUs;
            pr.seq = p.pose.captureSequence;
            pr.valid = p.pose.valid;
            comms::setText(pr.status, comms::toString(p.pose.status));
            pr.ref_T_head = p.pose.ref_T_head;
            std::size_t len = core::formatPoseRow(pr, row, sizeof row);
            len += static_cast<std::size_t>(std::snprintf(row + len, sizeof row - len, ",%s,%.3f\n",
                                                          comms::toString(p.state),
                                                          static_cast<double>(lat)));
            std::fwrite(row, 1, len, csv);
          }
          if (now - lastWatchdog > 1'000'000'000) {
            sdNotify("WATCHDOG=1");
            lastWatchdog = now;
          }
          if (cfg.liveView && now - lastShown > 500'000'000) {
            lastShown = now;
            const double el = static_cast<double>(now - startNs) * 1e-9;
            std::fprintf(
                stderr,
                "\r  %6.1f s  %5.1f poses/s  %-22s valid %5.1f %%  latency %5.1f ms  t=(%.1f, "
                "%.1f, %.1f) mm   ",
                el, static_cast<double>(n + 1) / std::max(1e-3, el), comms::toString(p.pose.status),
                100.0 * static_cast<double>(valid.load()) / static_cast<double>(n + 1),
                static_cast<double>(lat), p.pose.ref_T_head.translation().x(),
                p.pose.ref_T_head.translation().y(), p.pose.ref_T_head.translation().z());
          }
        }
        publishDone.store(true);
      },
      place(ThreadId::Publish)));

  threads.push_back(startThread(
      ThreadId::Gpio,
      [&] {
        hal::ClockMapper clock(300);
        core::PoseHistory history(128);
        hal::gpio::Interlock interlock(ic);
        PipelineState state = PipelineState::Acquire;
        bool checked = false;
        // A pulse waits for the pose of its frame: one frame period plus the worst latency.
        const std::int64_t holdNs = framePeriodUs * 1000 + 100'000'000;
        std::int64_t last = nowNs();
        GpioPose g;
        pollfd pfd{trigIn ? trigIn->fd() : -1, POLLIN, 0};
        while (true) {
          const std::int64_t now = nowNs();
          heartbeat[3].store(now);
          while (qGpio.pop(g)) {
            clock.add(g.deviceUs, g.hostNs);
            history.add(g.deviceUs, g.pose, g.valid);
            interlock.onPose(now, g.pose, g.valid);
            state = g.state;
            if (state == PipelineState::Lost || state == PipelineState::Acquire) checked = false;
            if (cfg.gpio.targetCheck == TargetCheck::OnTracking && !checked && g.valid &&
                state == PipelineState::Tracking) {
              interlock.targetCheck();
              checked = true;
            }
          }
          if (faulted.load()) {
            interlock.fault();
            state = PipelineState::Fault;
          }
          if (trigIn) triggers.run(*trigIn, clock, history, now, holdNs);
          if (interlockOut) {
            const bool before = interlockOut->level();
            interlock.apply(*interlockOut, now);
            if (before) ilHighNs.fetch_add(now - last);
            if (!before && interlockOut->level()) ilRises.fetch_add(1);
          }
          if (ledOut) (void)ledOut->set(hal::gpio::ledLevel(ledFor(state), now));
          last = now;
          if (publishDone.load() && qGpio.size() == 0) break;
          if (pfd.fd >= 0) {
            (void)::poll(&pfd, 1, 1);
          } else {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
          }
        }
        triggers.flush(clock, history);  // no pulse is dropped, even at shutdown
        if (interlockOut) (void)interlockOut->set(false);
        if (ledOut) (void)ledOut->set(false);
        gpioDone.store(true);
      },
      place(ThreadId::Gpio)));
  sdNotify("READY=1");

  // Watchdog: a stage without a heartbeat for stallS is stalled.
  const auto stallNs = static_cast<std::int64_t>(cfg.stallS * 1e9);
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (gpioDone.load()) break;
    const std::int64_t now = nowNs();
    const bool doneStage[kStages] = {captureDone[0].load() && captureDone[1].load(),
                                     trackDone.load(), publishDone.load(), gpioDone.load()};
    static constexpr const char* kStall[kStages] = {"capture stage stalled", "track stage stalled",
                                                    "publish stage stalled", "gpio stage stalled"};
    for (int s = 0; s < kStages && !faulted.load(); ++s) {
      const std::int64_t hb = heartbeat[s].load();
      if (hb != 0 && !doneStage[s] && now - hb > stallNs) {
        faulted.store(true);
        sm.fault(kStall[s]);
        report.faultReason = kStall[s];
        report.exitCode = 3;
        if (s == 3 && interlockOut) (void)interlockOut->set(false);  // the gpio thread is stuck
        std::fprintf(stderr, "\nnasion run: FAULT: %s; interlock low\n", kStall[s]);
        // Give the gpio thread a moment to drive the interlock low, then stop everything.
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        stop.store(true);
      }
    }
    if (stop.load() && (trackDone.load() || faulted.load())) {
      // Stopping: the publish and gpio threads drain what is queued, then end.
      const std::int64_t deadline = nowNs() + 1'000'000'000;
      while (!gpioDone.load() && nowNs() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      if (!gpioDone.load()) {
        // A stage that does not stop cannot be joined: fail safe and let systemd restart us.
        if (interlockOut) (void)interlockOut->set(false);
        std::fprintf(stderr, "nasion run: a stage did not stop; exiting with the interlock low\n");
        std::fflush(nullptr);
        std::_Exit(3);
      }
      break;
    }
  }
  stop.store(true);
  for (auto& t : threads) t.join();
  if (csv) std::fclose(csv);

  report.wallS = static_cast<double>(nowNs() - startNs) * 1e-9;
  report.cpuCores = (cpuSeconds() - cpu0) / std::max(1e-9, report.wallS);
  report.poses = frames.load();
  report.valid = valid.load();
  std::vector<float> lat(
      latencies.begin(),
      latencies.begin() + static_cast<std::ptrdiff_t>(std::min(report.poses, kMaxFrames)));
  std::sort(lat.begin(), lat.end());
  const auto pct = [&](double q) {
    return lat.empty()
               ? 0.0
               : static_cast<double>(
                     lat[std::min(lat.size() - 1,
                                  static_cast<std::size_t>(q * static_cast<double>(lat.size())))]);
  };
  for (int k = 0; k < 3; ++k) {
    std::vector<float> v(
        stageMs[k].begin(),
        stageMs[k].begin() + static_cast<std::ptrdiff_t>(std::min(report.poses, kMaxFrames)));
    std::sort(v.begin(), v.end());
    report.stageP50Ms[k] = v.empty() ? 0.0 : static_cast<double>(v[v.size() / 2]);
    report.stageP99Ms[k] = v.empty() ? 0.0 : static_cast<double>(v[v.size() * 99 / 100]);
  }
  report.latencyP50Ms = pct(0.5);
  report.latencyP99Ms = pct(0.99);
  report.latencyMaxMs = lat.empty() ? 0.0 : static_cast<double>(lat.back());
  for (int d = 0; d < 2; ++d) {
    report.captureDrops[d] = captureDrops[d].load();
    report.corruptBlocks[d] = src[d]->counters().corruptBlocks;
  }
  report.skippedAcquiring = skippedAcq.load();
  report.skippedTracking = skippedTrk.load();
  report.masterAlone = alone.load();
  report.publishDrops = publishDrops.load();
  report.decodeErrors = stage.decodeErrors();
  report.transitions = sm.transitions();
  report.pulses = triggers.counters().pulses;
  report.pulsesInvalid = triggers.counters().invalidPoses;
  report.pulseLogFailures = triggers.counters().logFailures;
  report.interlockRises = ilRises.load();
  report.interlockHighS = static_cast<double>(ilHighNs.load()) * 1e-9;
  report.interlockLowAtExit = !interlockOut || !interlockOut->level();
  report.finalState = sm.state();
  auto truth = eval::loadSamples(dir + "/truth.csv");
  if (truth.ok()) {
    collected.resize(std::min(report.poses, kMaxFrames));
    std::sort(collected.begin(), collected.end(),
              [](const eval::Sample& a, const eval::Sample& b) { return a.tUs < b.tUs; });
    const eval::Report r = eval::compare(collected, *truth);
    report.haveTruth = true;
    report.rmsdMm = r.overall.translationRmsdMm;
    report.rmsdDeg = r.overall.rotationRmsdDeg;
    report.failurePct = r.overall.failureRatePct;
  }
  return report;
}

std::string formatReport(const ApplianceConfig& cfg, const ApplianceReport& r) {
  char buf[1536];
  const auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  int n = std::snprintf(
      buf, sizeof buf,
      "nasion run: %s: %zu poses in %.1f s (%.1f/s), %.2f %% valid; latency p50 %.1f ms, p99 "
      "%.1f ms, max %.1f ms; CPU %.2f cores\n"
      "nasion run: stages p50/p99: decode %.1f/%.1f ms, track %.1f/%.1f ms, pair complete -> "
      "tracked %.1f/%.1f ms\n"
      "nasion run: drops: capture %llu/%llu, skipped pairs %llu while tracking (%llu while "
      "acquiring), master alone %llu, publish %llu; corrupt blocks %llu/%llu, decode errors %llu\n"
      "nasion run: %llu TMS pulses (%llu without a valid pose); interlock high %.1f s, %llu "
      "rises, %s at exit; final state %s%s%s\n",
      cfg.input.replayDir.c_str(), r.poses, r.wallS, static_cast<double>(r.poses) / r.wallS,
      r.poses ? 100.0 * static_cast<double>(r.valid) / static_cast<double>(r.poses) : 0.0,
      r.latencyP50Ms, r.latencyP99Ms, r.latencyMaxMs, r.cpuCores, r.stageP50Ms[0], r.stageP99Ms[0],
      r.stageP50Ms[1], r.stageP99Ms[1], r.stageP50Ms[2], r.stageP99Ms[2], u(r.captureDrops[0]),
      u(r.captureDrops[1]), u(r.skippedTracking), u(r.skippedAcquiring), u(r.masterAlone),
      u(r.publishDrops), u(r.corruptBlocks[0]), u(r.corruptBlocks[1]), u(r.decodeErrors),
      u(r.pulses), u(r.pulsesInvalid), r.interlockHighS, u(r.interlockRises),
      r.interlockLowAtExit ? "low" : "HIGH", comms::toString(r.finalState),
      r.faultReason.empty() ? "" : ": ", r.faultReason.c_str());
  std::string s(buf, static_cast<std::size_t>(std::max(0, n)));
  if (r.haveTruth) {
    n = std::snprintf(buf, sizeof buf,
                      "nasion run: against truth.csv: translation RMSD %.3f mm, rotation RMSD "
                      "%.3f deg, failure rate %.2f %%\n",
                      r.rmsdMm, r.rmsdDeg, r.failurePct);
    s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  }
  return s;
}

}  // namespace nasion::firmware
