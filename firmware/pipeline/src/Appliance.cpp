// BOOT (every part the stages need, every allocation), then the topology's threads under the
// watchdog until the source ends or a stop is asked for, then the run's report.
#include "nasion/firmware/Appliance.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "nasion/firmware/Topology.hpp"
#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::firmware {

namespace {

double cpuSeconds() noexcept {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

std::string orDefault(const std::string& v, std::string_view d) {
  return v.empty() ? std::string(d) : v;
}

hal::gpio::BackendKind backendKind(GpioBackendKind k) noexcept {
  switch (k) {
    case GpioBackendKind::Sim:
      return hal::gpio::BackendKind::Sim;
    case GpioBackendKind::Libgpiod:
      return hal::gpio::BackendKind::Libgpiod;
    case GpioBackendKind::None:
      break;
  }
  return hal::gpio::BackendKind::None;
}

// Capture buffers per device: 8 queued (a detection frame's worth at 30 Hz), 2 held by the pairer,
// 1 being tracked, 1 being read.
constexpr std::size_t kPoolDepth = 12;

// Everything BOOT makes, owned for the run.
struct Parts {
  const board::BoardSpec* board = nullptr;
  std::unique_ptr<hal::CaptureSource> sources[2];
  core::DeviceCalibration calibration[2];
  std::unique_ptr<landmarks::Detector> detector;
  std::unique_ptr<TrackStage> track;
  std::unique_ptr<comms::Publisher> publisher;
  std::unique_ptr<hal::gpio::Backend> ownedGpio;
  hal::gpio::Backend* gpio = nullptr;
  std::unique_ptr<hal::gpio::InputLine> trigger;
  std::unique_ptr<hal::gpio::OutputLine> interlock, led;
  hal::gpio::EdgeSink* replayedTriggers = nullptr;
  std::unique_ptr<hal::gpio::PulseLog> pulseLog;
  std::unique_ptr<TriggerStage> triggers;
  std::unique_ptr<hal::usb::KinectMonitor> usb;  // live only
  std::unique_ptr<hal::gpio::OutputLine> sync;   // live only, where the board has a sync line
  std::FILE* csv = nullptr;
  ~Parts() {
    if (csv) std::fclose(csv);
  }
  std::int64_t framePeriodUs() const { return hal::framePeriodUs(sources[0]->info().config.fps); }
};

core::Status openSources(const ApplianceConfig& cfg, Parts& p) {
  const std::string& dir = cfg.input.replayDir;
  const std::string paths[2] = {dir + "/master.mkv", dir + "/subordinate.mkv"};
  for (int d = 0; d < 2; ++d) {
    hal::SourceSpec spec;
    spec.kind = dir.empty() ? hal::SourceKind::Live : hal::SourceKind::Recorded;
    spec.path = paths[d];
    spec.serial = d == 0 ? cfg.input.masterSerial : cfg.input.subordinateSerial;
    spec.poolDepth = kPoolDepth;
    auto s = hal::openCaptureSource(spec);
    if (!s.ok()) return core::makeError(cfg.source + ": " + s.error().message);
    p.sources[d] = std::move(s.value());
    const std::string& where = dir.empty() ? spec.serial : paths[d];
    auto c = core::parseK4aCalibration(p.sources[d]->info().calibrationJson, where);
    if (!c.ok()) return c.error();
    p.calibration[d] = c.value();
  }
  return core::Ok{};
}

core::Status openTracker(const ApplianceConfig& cfg, Parts& p) {
  const std::string& dir = cfg.input.replayDir;
  const std::string rigPath = orDefault(cfg.rigPath, dir + "/rig.json");
  auto rig = core::loadRig(rigPath);
  if (!rig.ok()) return rig.error();
  const std::string where[2] = {dir.empty() ? "the master device" : dir + "/master.mkv",
                                dir.empty() ? "the subordinate device" : dir + "/subordinate.mkv"};
  std::string serials[2];
  for (int d = 0; d < 2; ++d) {
    serials[d] = p.sources[d]->info().device.serial;
    if (serials[d].empty()) serials[d] = p.calibration[d].serial;
  }
  if (core::Status s = core::checkRigSerials(*rig, rigPath, serials, where); !s.ok()) return s;
  auto phm = phm::loadPhm(orDefault(cfg.phmPath, dir + "/subject.phm"));
  if (!phm.ok()) return phm.error();
  const hal::DeviceConfig& mc = p.sources[0]->info().config;
  auto views = rigViews(p.calibration, *rig, mc.colorResolution, mc.depthMode, where);
  if (!views.ok()) return views.error();
  auto det = landmarks::Detector::create(landmarks::kDefaultModel,
                                         cfg.blazeFace ? landmarks::defaultBlazeFaceModel() : "");
  if (!det.ok()) return det.error();
  p.detector = std::move(det.value());
  p.track = std::make_unique<TrackStage>(cfg.tracker, *views, *phm, *p.detector);
  return core::Ok{};
}

core::Status openPublisher(const ApplianceConfig& cfg, Parts& p) {
  comms::DdsConfig dc;
  dc.domainId = cfg.ddsDomain;
  dc.cycloneConfig = "file://" + orDefault(cfg.ddsProfile, std::string(NASION_BOARD_DIR "/") +
                                                               std::string(p.board->ddsProfile));
  dc.fps = p.sources[0]->info().config.fps;
  auto pub = comms::Publisher::create(dc);
  if (!pub.ok()) return pub.error();
  p.publisher = std::move(pub.value());
  return core::Ok{};
}

// The trigger input, the interlock and LED outputs; on a replay the trigger line's edge sink,
// where the recording's trigger track goes.
core::Status openGpio(const ApplianceConfig& cfg, hal::gpio::Backend* given, Parts& p) {
  if (cfg.gpio.backend == GpioBackendKind::None) return core::Ok{};
  const board::BoardSpec& b = *p.board;
  const std::string trig = orDefault(cfg.gpio.triggerLine, b.triggerLine);
  const std::string il = orDefault(cfg.gpio.interlockLine, b.interlockLine);
  const std::string led = orDefault(cfg.gpio.ledLine, b.ledLine);
  p.gpio = given;
  if (p.gpio == nullptr) {
    auto o = hal::gpio::openBackend(backendKind(cfg.gpio.backend),
                                    orDefault(cfg.gpio.chip, b.gpioChip), {trig, il, led});
    if (!o.ok()) return o.error();
    p.ownedGpio = std::move(o.value());
    p.gpio = p.ownedGpio.get();
  }
  auto in = p.gpio->requestInput(trig, cfg.gpio.trigger.edge);
  if (!in.ok()) return in.error();
  p.trigger = std::move(in.value());
  auto out = p.gpio->requestOutput(il);
  if (!out.ok()) return out.error();
  p.interlock = std::move(out.value());
  auto l = p.gpio->requestOutput(led);
  if (!l.ok()) return l.error();
  p.led = std::move(l.value());
  if (!cfg.input.replayDir.empty()) p.replayedTriggers = p.gpio->edgeSink(trig);
  return core::Ok{};
}

core::Status openOutputs(const ApplianceConfig& cfg, Parts& p) {
  if (!cfg.gpio.pulseLog.empty()) {
    auto l = hal::gpio::PulseLog::open(cfg.gpio.pulseLog);
    if (!l.ok()) return l.error();
    p.pulseLog = std::move(l.value());
  }
  p.triggers = std::make_unique<TriggerStage>(cfg.gpio.trigger, p.framePeriodUs(),
                                              p.publisher.get(), p.pulseLog.get());
  if (!cfg.posesCsv.empty()) {
    p.csv = std::fopen(cfg.posesCsv.c_str(), "w");
    if (p.csv == nullptr) return core::makeError(cfg.posesCsv + ": cannot create");
    std::fprintf(p.csv, "%s,state,latency_ms\n", core::kPoseCsvHeader);
  }
  return core::Ok{};
}

// Live devices only: the USB monitor and, where the board has the line, the sync output.
core::Status openLive(const ApplianceConfig& cfg, Parts& p) {
  if (!cfg.input.replayDir.empty()) return core::Ok{};
  auto m = hal::usb::KinectMonitor::create();
  if (!m.ok()) return m.error();
  p.usb = std::move(m.value());
  if (p.gpio != nullptr && !p.board->syncLine.empty()) {
    auto l = p.gpio->requestOutput(std::string(p.board->syncLine));
    if (!l.ok()) return l.error();
    p.sync = std::move(l.value());
  }
  return core::Ok{};
}

core::Status boot(const ApplianceConfig& cfg, const ApplianceHooks& hooks, StateMachine& sm,
                  Parts& p) {
  if (core::Status s = validate(cfg); !s.ok()) return s;
  p.board = board::findBoard(cfg.board);
  if (core::Status s = openSources(cfg, p); !s.ok()) return s;
  sm.devicesFound();
  if (core::Status s = openTracker(cfg, p); !s.ok()) return s;
  if (core::Status s = openPublisher(cfg, p); !s.ok()) return s;
  if (core::Status s = openGpio(cfg, hooks.gpio, p); !s.ok()) return s;
  if (core::Status s = openOutputs(cfg, p); !s.ok()) return s;
  if (core::Status s = openLive(cfg, p); !s.ok()) return s;
  sm.devicesReady();
  return core::Ok{};
}

TopologyParts topologyParts(const ApplianceConfig& cfg, Parts& p, StateMachine& sm) {
  TopologyParts t;
  t.board = p.board;
  t.sources[0] = p.sources[0].get();
  t.sources[1] = p.sources[1].get();
  t.replayedTriggers = p.replayedTriggers;
  t.track = p.track.get();
  t.states = &sm;
  t.publisher = p.publisher.get();
  t.triggers = p.triggers.get();
  t.lines = {p.trigger.get(), p.interlock.get(), p.led.get()};
  t.syncLine = p.sync.get();
  t.syncTrain.periodNs = 1'000'000'000 / p.sources[0]->info().config.fps;
  t.usb = p.usb.get();
  t.serials[0] = cfg.input.masterSerial;
  t.serials[1] = cfg.input.subordinateSerial;
  return t;
}

TopologyConfig topologyConfig(const ApplianceConfig& cfg, const ApplianceHooks& hooks,
                              const Parts& p) {
  TopologyConfig t;
  t.capture = {!cfg.input.replayDir.empty(), cfg.input.fast, cfg.input.durationS};
  t.pairing.fps = p.sources[0]->info().config.fps;
  t.pairing.subordinateDelayUs = p.sources[1]->info().config.subordinateDelayOffMasterUs;
  t.pairing.fast = cfg.input.fast;
  // Of a device's kPoolDepth buffers: the queue's 8, the pair being tracked and the one being
  // read; the pairer holds the rest. As fast as possible, a full pool would drop a capture.
  t.pairing.holdPerDevice = kPoolDepth - CaptureQueue::capacity() - 2;
  t.pose = {cfg.tracker.method, hooks.stallTrackAfter};
  t.publish = {cfg.liveView, p.csv};
  t.gpio.interlock = cfg.gpio.interlock;
  t.gpio.interlock.framePeriodNs = p.framePeriodUs() * 1500;  // 1.5 periods: jitter is no loss
  t.gpio.targetCheck = cfg.gpio.targetCheck;
  t.gpio.holdNs = p.framePeriodUs() * 1000 + 100'000'000;  // a frame period + the worst latency
  t.stallNs = static_cast<std::int64_t>(cfg.stallS * 1e9);
  t.onPose = hooks.onPose;
  return t;
}

// The main thread while the stages run: the watchdog, and the orderly end.
void supervise(Topology& top, StateMachine& sm, hal::gpio::OutputLine* interlock,
               std::atomic<bool>& stop, ApplianceReport& report) {
  while (!top.gpio.done()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (stop.load()) top.requestStop();
    if (report.exitCode == 0) {
      if (const char* stalled = top.watchdog.check(monotonicNs())) {
        top.gpio.fault();
        sm.fault(stalled);
        report.faultReason = stalled;
        report.exitCode = 3;
        if (stalled == Topology::kGpioStalled && interlock) (void)interlock->set(false);
        std::fprintf(stderr, "\nnasion run: FAULT: %s; interlock low\n", stalled);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the gpio thread acts first
        top.requestStop();
      }
    }
    if (top.stopRequested() && (top.pose.done() || report.exitCode != 0)) {
      // Stopping: the publish and gpio threads drain what is queued, then end.
      const std::int64_t deadline = monotonicNs() + 1'000'000'000;
      while (!top.gpio.done() && monotonicNs() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      if (!top.gpio.done()) {
        // A stage that does not stop cannot be joined: fail safe and let systemd restart us.
        if (interlock) (void)interlock->set(false);
        std::fprintf(stderr, "nasion run: a stage did not stop; exiting with the interlock low\n");
        std::fflush(nullptr);
        std::_Exit(3);
      }
      break;
    }
  }
}

void fillReport(const ApplianceConfig& cfg, const Parts& p, const Topology& top,
                const StateMachine& sm, ApplianceReport& r) {
  r.poses = top.stats.poses();
  r.valid = top.stats.valid();
  const LatencySummary lat = top.stats.latency();
  r.latencyP50Ms = lat.p50Ms;
  r.latencyP99Ms = lat.p99Ms;
  r.latencyMaxMs = lat.maxMs;
  for (int k = 0; k < RunStats::kStages; ++k) {
    r.stageP50Ms[k] = top.stats.stage(k).p50Ms;
    r.stageP99Ms[k] = top.stats.stage(k).p99Ms;
  }
  for (int d = 0; d < 2; ++d) {
    r.captureDrops[d] = top.capture[d].drops();
    r.corruptBlocks[d] = p.sources[d]->counters().corruptBlocks;
  }
  const PoseStageCounters pc = top.pose.counters();
  r.skippedAcquiring = pc.skippedAcquiring;
  r.skippedTracking = pc.skippedTracking;
  r.publishDrops = pc.publishDrops;
  r.masterAlone = top.pairing.counters().masterAlone;
  r.decodeErrors = p.track->decodeErrors();
  r.transitions = sm.transitions();
  r.pulses = p.triggers->counters().pulses;
  r.pulsesInvalid = p.triggers->counters().invalidPoses;
  r.pulseLogFailures = p.triggers->counters().logFailures;
  const GpioStageCounters gc = top.gpio.counters();
  r.interlockRises = gc.interlockRises;
  r.interlockHighS = gc.interlockHighS;
  r.interlockLowAtExit = top.gpio.interlockLow();
  r.finalState = sm.state();
  auto truth = eval::loadSamples(cfg.input.replayDir + "/truth.csv");
  if (truth.ok()) {
    const eval::Report e = top.stats.compare(*truth);
    r.haveTruth = true;
    r.rmsdMm = e.overall.translationRmsdMm;
    r.rmsdDeg = e.overall.rotationRmsdDeg;
    r.failurePct = e.overall.failureRatePct;
  }
}

}  // namespace

core::Expected<ApplianceReport> runAppliance(const ApplianceConfig& cfg,
                                             const ApplianceHooks& hooks) {
  std::atomic<bool> localStop{false};
  std::atomic<bool>& stop = hooks.stop != nullptr ? *hooks.stop : localStop;
  StateMachine sm(cfg.state);
  Parts parts;
  if (core::Status s = boot(cfg, hooks, sm, parts); !s.ok()) return s.error();

  const std::int64_t startNs = monotonicNs();
  const double cpu0 = cpuSeconds();
  ApplianceReport report;
  Topology top(topologyParts(cfg, parts, sm), topologyConfig(cfg, hooks, parts), startNs);
  top.start();
  sdNotify("READY=1");
  supervise(top, sm, parts.interlock.get(), stop, report);
  top.requestStop();
  top.join();
  stop.store(true);

  report.wallS = static_cast<double>(monotonicNs() - startNs) * 1e-9;
  report.cpuCores = (cpuSeconds() - cpu0) / std::max(1e-9, report.wallS);
  fillReport(cfg, parts, top, sm, report);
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
