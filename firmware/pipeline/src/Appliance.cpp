// BOOT (every part the stages need, every allocation), then the topology's threads under the
// watchdog until the source ends or a stop is asked for, then the run's report.
#include "nasion/firmware/Appliance.hpp"

#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <thread>
#include <vector>

#include "nasion/firmware/FailSafe.hpp"
#include "nasion/firmware/InstallPaths.hpp"
#include "nasion/firmware/LoopingSource.hpp"
#include "nasion/firmware/Topology.hpp"
#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/tracking/core/PoseCsv.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::firmware {

namespace {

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
  LoopPeriod loopPeriod;  // input.loop: the two looping replays' common period
  std::unique_ptr<hal::CaptureSource> sources[2];
  core::DeviceCalibration calibration[2];
  std::unique_ptr<landmarks::Detector> detector;
  std::unique_ptr<TrackStage> track;
  std::unique_ptr<comms::Publisher> publisher;
  comms::HeadModelMsg headModel;            // the PHM's named points, published once at start
  phm::HeadModel model;                     // the tracker's, kept for the OpenIGTLink model
  std::unique_ptr<comms::IgtlServer> igtl;  // igtl.enabled only
  std::unique_ptr<RecordStage> record;      // output.record only
  std::unique_ptr<hal::gpio::Backend> ownedGpio;
  hal::gpio::Backend* gpio = nullptr;
  std::unique_ptr<hal::gpio::InputLine> trigger;
  std::unique_ptr<hal::gpio::OutputLine> interlock, led;
  std::unique_ptr<hal::gpio::OutputLine> heartbeat;  // where the board has the relay's line
  std::unique_ptr<hal::gpio::InputLine> confirm;     // where the board has a confirm input
  hal::gpio::EdgeSink* replayedTriggers = nullptr;
  std::unique_ptr<hal::gpio::PulseLog> pulseLog;
  std::unique_ptr<PulseQueue> pulses = std::make_unique<PulseQueue>();
  std::unique_ptr<TriggerStage> triggers;
  std::string sessionId;
  std::unique_ptr<hal::usb::KinectMonitor> usb;  // live only
  std::unique_ptr<hal::gpio::OutputLine> sync;   // live only, where the board has a sync line
  std::FILE* csv = nullptr;
  double bootS[3] = {0, 0, 0};  // devices, tracker, the rest
  ~Parts() {
    if (csv) std::fclose(csv);
  }
  std::int64_t framePeriodUs() const { return hal::framePeriodUs(sources[0]->info().config.fps); }
};

core::Status openSources(const ApplianceConfig& cfg, const ApplianceHooks& hooks, Parts& p) {
  const std::string& dir = cfg.input.replayDir;
  const std::string paths[2] = {dir + "/master.mkv", dir + "/subordinate.mkv"};
  // Live: the subordinate first, then the master, whose start begins the sync pulses (the SDK's
  // rule for wired sync: a subordinate started late misses the master's first frames).
  const int order[2] = {dir.empty() ? 1 : 0, dir.empty() ? 0 : 1};
  for (const int d : order) {
    hal::SourceSpec spec;
    spec.kind = dir.empty() ? hal::SourceKind::Live : hal::SourceKind::Recorded;
    spec.path = paths[d];
    spec.serial = d == 0 ? cfg.input.masterSerial : cfg.input.subordinateSerial;
    if (dir.empty()) spec.config = liveDeviceConfig(cfg.input, d);
    spec.poolDepth = kPoolDepth;
    auto s = hal::openCaptureSource(spec);
    if (!s.ok()) return core::makeError(cfg.source + ": " + s.error().message);
    p.sources[d] = std::move(s.value());
    if (cfg.input.loop && !dir.empty())
      p.sources[d] = std::make_unique<LoopingSource>(std::move(p.sources[d]), p.loopPeriod);
    if (hooks.wrapSource) p.sources[d] = hooks.wrapSource(d, std::move(p.sources[d]));
    const std::string& where = dir.empty() ? spec.serial : paths[d];
    auto c = core::parseK4aCalibration(p.sources[d]->info().calibrationJson, where);
    if (!c.ok()) return c.error();
    p.calibration[d] = c.value();
  }
  return core::Ok{};
}

// HeadModel (transient-local: a navigator that joins later still gets it): the subject and the
// PHM's named points, in S_head.
void fillHeadModel(const phm::HeadModel& m, comms::HeadModelMsg& out) {
  comms::setText(out.subjectId, m.subjectId.c_str());
  out.pointCount = 0;
  for (const phm::NamedPoint& q : m.points) {
    if (out.pointCount == comms::HeadModelMsg::kMaxPoints) break;
    comms::NamedPointMsg& o = out.points[out.pointCount++];
    comms::setText(o.name, q.name.c_str());
    o.pMm = q.pMm;
  }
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
  fillHeadModel(*phm, p.headModel);
  const hal::DeviceConfig& mc = p.sources[0]->info().config;
  auto views = rigViews(p.calibration, *rig, mc.colorResolution, mc.depthMode, where);
  if (!views.ok()) return views.error();
  auto det =
      landmarks::Detector::create(landmarks::kDefaultModel, cfg.blazeFace ? blazeFaceModel() : "");
  if (!det.ok()) return det.error();
  p.detector = std::move(det.value());
  p.track = std::make_unique<TrackStage>(cfg.tracker, *views, *phm, *p.detector);
  p.model = std::move(*phm);
  return core::Ok{};
}

// The OpenIGTLink server: its targets are named points of the PHM; the PHM's named points and
// surface are the model every client gets on connect.
core::Status openIgtl(const ApplianceConfig& cfg, Parts& p) {
  if (!cfg.igtl.enabled) return core::Ok{};
  comms::IgtlConfig ic;
  ic.port = static_cast<std::uint16_t>(cfg.igtl.port);
  std::string_view rest = cfg.igtl.targets;
  while (!rest.empty()) {
    const std::size_t comma = std::min(rest.find(','), rest.size());
    std::string_view name = rest.substr(0, comma);
    rest.remove_prefix(std::min(comma + 1, rest.size()));
    while (!name.empty() && name.front() == ' ') name.remove_prefix(1);
    while (!name.empty() && name.back() == ' ') name.remove_suffix(1);
    if (name.empty()) continue;
    const phm::NamedPoint* np = p.model.find(name);
    if (np == nullptr)
      return core::makeError(cfg.source + ": key 'igtl.targets': '" + std::string(name) +
                             "' is not a named point of the head model");
    ic.targets.push_back({std::string(name), np->pMm});
  }
  auto server = comms::IgtlServer::create(ic);
  if (!server.ok()) return core::makeError(cfg.source + ": " + server.error().message);
  comms::IgtlModel m;
  for (const phm::NamedPoint& np : p.model.points) m.points.push_back({np.name, np.pMm});
  for (const Eigen::Vector3f& v : p.model.vertices) m.vertices.push_back({v.x(), v.y(), v.z()});
  m.triangles = p.model.triangles;
  if (core::Status s = (*server)->setModel(m, wallNs()); !s.ok()) return s;
  p.igtl = std::move(server.value());
  return core::Ok{};
}

core::Status openPublisher(const ApplianceConfig& cfg, Parts& p) {
  comms::DdsConfig dc;
  dc.domainId = cfg.ddsDomain;
  dc.cycloneConfig = cfg.ddsProfile.empty() ? defaultDdsUri(installPaths(), p.board->ddsProfile,
                                                            std::getenv("CYCLONEDDS_URI"))
                                            : "file://" + cfg.ddsProfile;
  dc.fps = p.sources[0]->info().config.fps;
  dc.security.enabled = cfg.ddsSecurity.enabled;
  dc.security.dir = cfg.ddsSecurity.dir;
  dc.security.identity = orDefault(cfg.ddsSecurity.identity, "box");
  dc.security.pluginDir = cfg.ddsSecurity.pluginDir;
  dc.readCommands = true;  // nasion/command: taken or refused by the pulse.io stage's policy
  auto pub = comms::Publisher::create(dc);
  if (!pub.ok()) return pub.error();
  p.publisher = std::move(pub.value());
  (void)p.publisher->publish(p.headModel);  // as HeadPose: a failed write is not fatal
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
  const std::string beat(b.heartbeatLine);
  const std::string confirm = orDefault(cfg.gpio.confirmLine, b.confirmLine);
  p.gpio = given;
  if (p.gpio == nullptr) {
    std::vector<std::string> simLines{trig, il, led};
    if (!beat.empty()) simLines.push_back(beat);
    if (!confirm.empty()) simLines.push_back(confirm);
    auto o = hal::gpio::openBackend(backendKind(cfg.gpio.backend),
                                    orDefault(cfg.gpio.chip, b.gpioChip), simLines);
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
  if (!beat.empty()) {
    auto h = p.gpio->requestOutput(beat);
    if (!h.ok()) return h.error();
    p.heartbeat = std::move(h.value());
  }
  if (!confirm.empty()) {
    auto c = p.gpio->requestInput(confirm, hal::gpio::Edge::Rising);
    if (!c.ok()) return c.error();
    p.confirm = std::move(c.value());
  }
  if (!cfg.input.replayDir.empty()) p.replayedTriggers = p.gpio->edgeSink(trig);
  return core::Ok{};
}

// The session a run's pulse log belongs to: the configured one, or the start time (UTC).
std::string sessionIdOf(const ApplianceConfig& cfg) {
  if (!cfg.sessionId.empty()) return cfg.sessionId;
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[40];
  std::strftime(b, sizeof b, "%Y%m%dT%H%M%SZ", &tm);
  return std::string(b) + "-" + std::to_string(::getpid());
}

core::Status openPulseLog(const ApplianceConfig& cfg, Parts& p) {
  p.sessionId = sessionIdOf(cfg);
  if (cfg.gpio.pulseLog.empty()) return core::Ok{};
  std::string path = cfg.gpio.pulseLog;
  for (std::size_t at; (at = path.find("{session}")) != std::string::npos;)
    path.replace(at, 9, p.sessionId);
  hal::gpio::PulseLogHeader h;
  h.sessionId = p.sessionId;
  h.boxSerial = p.sources[0]->info().device.serial;
  h.software = std::string("nasion ") + NASION_VERSION;
  h.configHash = cfg.configHash;
  auto l = hal::gpio::PulseLog::open(path, h);
  if (!l.ok()) return core::makeError("gpio.pulse_log: " + l.error().message);
  p.pulseLog = std::move(l.value());
  return core::Ok{};
}

core::Status openOutputs(const ApplianceConfig& cfg, Parts& p) {
  if (core::Status s = openPulseLog(cfg, p); !s.ok()) return s;
  p.triggers = std::make_unique<TriggerStage>(cfg.gpio.trigger, p.framePeriodUs(), p.pulses.get());
  if (!cfg.posesCsv.empty()) {
    p.csv = std::fopen(cfg.posesCsv.c_str(), "w");
    if (p.csv == nullptr) return core::makeError(cfg.posesCsv + ": cannot create");
    std::fprintf(p.csv, "%s,state,latency_ms\n", core::kPoseCsvHeader);
  }
  return core::Ok{};
}

// output.record: the directory, the rig and head model the run uses copied in (a session as
// `nasion record` makes), and the two recordings opened.
core::Status openRecording(const ApplianceConfig& cfg, Parts& p) {
  if (cfg.recordDir.empty()) return core::Ok{};
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(cfg.recordDir, ec);
  if (ec) return core::makeError("output.record: " + cfg.recordDir + ": " + ec.message());
  ec.clear();
  const std::string& dir = cfg.input.replayDir;
  const std::pair<std::string, const char*> copies[] = {
      {orDefault(cfg.rigPath, dir + "/rig.json"), "/rig.json"},
      {orDefault(cfg.phmPath, dir + "/subject.phm"), "/subject.phm"}};
  if (!dir.empty() && fs::equivalent(dir, cfg.recordDir, ec))
    return core::makeError("output.record: " + cfg.recordDir + " is the session being replayed");
  for (const auto& [from, name] : copies) {
    fs::copy_file(from, cfg.recordDir + name, fs::copy_options::overwrite_existing, ec);
    if (ec) return core::makeError("output.record: " + from + ": " + ec.message());
  }
  auto r = RecordStage::create(cfg.recordDir, p.sources[0]->info(), p.sources[1]->info());
  if (!r.ok()) return r.error();
  p.record = std::move(r.value());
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
  const std::int64_t t0 = monotonicNs();
  // A stop asked for during BOOT (SIGTERM while the models load) ends it after the current step.
  const auto stopped = [&] { return hooks.stop != nullptr && hooks.stop->load(); };
  if (core::Status s = validate(cfg); !s.ok()) return s;
  p.board = board::findBoard(cfg.board);
  if (core::Status s = openSources(cfg, hooks, p); !s.ok() || stopped()) return s;
  const std::int64_t t1 = monotonicNs();
  sm.setTiming(static_cast<double>(p.framePeriodUs()) * 1e-6, cfg.stallS);
  sm.devicesFound();
  if (core::Status s = openTracker(cfg, p); !s.ok() || stopped()) return s;
  const std::int64_t t2 = monotonicNs();
  if (core::Status s = openPublisher(cfg, p); !s.ok() || stopped()) return s;
  if (core::Status s = openIgtl(cfg, p); !s.ok() || stopped()) return s;
  if (core::Status s = openGpio(cfg, hooks.gpio, p); !s.ok() || stopped()) return s;
  if (core::Status s = openOutputs(cfg, p); !s.ok() || stopped()) return s;
  if (core::Status s = openLive(cfg, p); !s.ok() || stopped()) return s;
  if (core::Status s = openRecording(cfg, p); !s.ok() || stopped()) return s;
  sm.devicesReady();
  p.bootS[0] = static_cast<double>(t1 - t0) * 1e-9;
  p.bootS[1] = static_cast<double>(t2 - t1) * 1e-9;
  p.bootS[2] = static_cast<double>(monotonicNs() - t2) * 1e-9;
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
  t.pulses = p.pulses.get();
  t.pulseLog = p.pulseLog.get();
  t.lines = {p.trigger.get(), p.interlock.get(), p.led.get(), p.heartbeat.get(), p.confirm.get()};
  t.syncLine = p.sync.get();
  t.syncTrain.periodNs = 1'000'000'000 / p.sources[0]->info().config.fps;
  t.usb = p.usb.get();
  t.igtl = p.igtl.get();
  t.record = p.record.get();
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
  // Wired sync (the master's Sync Out to the subordinate's Sync In): a pair is two images taken
  // together, to 1 ms (ten times what the SDK's examples allow); beyond, the sync is lost and the
  // master goes on alone (degraded) instead of being fused with an image of another moment.
  const bool wired = p.sources[0]->info().config.syncMode == hal::WiredSyncMode::Master &&
                     p.sources[1]->info().config.syncMode == hal::WiredSyncMode::Subordinate;
  t.pairing.syncToleranceUs = wired ? 1000 : 0;
  // Live, arrival is real time: a device clock that jumped is re-synchronised from it, and
  // captures that arrived apart are never one pair (hal::PairingConfig).
  t.pairing.resyncFromHostTimes = wired && cfg.input.replayDir.empty();
  // Of a device's kPoolDepth buffers: the queue's 8, the pair being tracked and the one being
  // read; the pairer holds the rest. As fast as possible, a full pool would drop a capture.
  t.pairing.holdPerDevice = kPoolDepth - CaptureQueue::capacity() - 2;
  t.pose = {cfg.tracker.method, hooks.stallTrackAfter};
  t.publish = {cfg.liveView, p.csv};
  t.gpio.interlock = cfg.gpio.interlock;
  // A pose holds the line high until its capture is 1.5 frame periods (jitter is no loss) plus
  // the p99 latency budget old (ARCHITECTURE.md 9).
  t.gpio.interlock.maxPoseAgeNs = p.framePeriodUs() * 1500 + 25'000'000;
  t.gpio.targetCheck = cfg.gpio.targetCheck;
  t.gpio.holdNs = p.framePeriodUs() * 1000 + 100'000'000;  // a frame period + the worst latency
  t.stallNs = static_cast<std::int64_t>(cfg.stallS * 1e9);
  t.onPose = hooks.onPose;
  t.beforePulseLogSync = hooks.beforePulseLogSync;
  // With DDS Security on, only a permitted participant can have written a command that arrives.
  t.commands.accept = p.publisher->secure() || cfg.allowUnauthenticatedCommands;
  return t;
}

// What ends a run as a FAULT (exit 3, interlock low; systemd restarts the service): a stalled
// stage, a fault the gpio stage latched (a storming trigger, a pulse log that fails), or the
// state machine's own FAULT (no frames at all). Returns the reason, or nullptr.
const char* faultOf(Topology& top, StateMachine& sm, const char* stalled) {
  if (stalled != nullptr) return stalled;
  const char* g = top.gpio.faultReason();
  if (g != nullptr && g != GpioStage::kSignalled) return g;
  if (sm.state() == PipelineState::Fault) return sm.reason();
  return nullptr;
}

void onFault(Topology& top, StateMachine& sm, hal::gpio::OutputLine* interlock, const char* why,
             const char* stalled, ApplianceReport& report) {
  top.gpio.fault(why);
  sm.requestFault(why);
  report.faultReason = why;
  report.exitCode = 3;
  if (stalled == Topology::kGpioStalled && interlock) (void)interlock->set(false);
  std::fprintf(stderr, "\nnasion run: FAULT: %s; interlock low\n", why);
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the gpio thread acts first
  top.requestStop();
}

// Once a minute the main thread hands the allocator's free pages back to the system. The steady
// state allocates nothing, but a re-acquisition does (OpenCV dnn inside BlazeFace, at every
// loss of the face) and so does Cyclone per sample; what they free fragments the threads' arena,
// whose resident size then grew in steps over an hour's soak (+6.8 MB) although nothing leaked
// (heaptrack). malloc_trim(0) releases every arena's free pages (glibc 2.8+). It takes each
// arena's lock briefly: a thread allocating meanwhile (a re-acquisition, a DDS write) waits;
// the gpio thread never allocates.
constexpr std::int64_t kHeapTrimPeriodNs = 60'000'000'000;

void trimHeap(ApplianceReport& report) {
#if defined(__GLIBC__)
  const std::int64_t t0 = monotonicNs();
  (void)malloc_trim(0);
  const double ms = static_cast<double>(monotonicNs() - t0) * 1e-6;
  ++report.heapTrims;
  report.heapTrimMaxMs = std::max(report.heapTrimMaxMs, ms);
#else
  (void)report;
#endif
}

// The main thread while the stages run: the watchdog (and systemd's, fed only while every stage
// beats), faults, and the orderly end.
void supervise(Topology& top, StateMachine& sm, hal::gpio::OutputLine* interlock,
               std::atomic<bool>& stop, ApplianceReport& report) {
  std::int64_t nextTrimNs = monotonicNs() + kHeapTrimPeriodNs;
  while (!top.gpio.done()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (stop.load()) top.requestStop();
    const std::int64_t now = monotonicNs();
    if (now >= nextTrimNs) {
      trimHeap(report);
      nextTrimNs = now + kHeapTrimPeriodNs;
    }
    const char* stalled = top.watchdog.check(now);
    if (stalled == nullptr) top.watchdog.notifyAlive(now);
    if (report.exitCode == 0) {
      if (const char* why = faultOf(top, sm, stalled))
        onFault(top, sm, interlock, why, stalled, report);
    }
    if (top.stopRequested() && (top.pose.done() || report.exitCode != 0)) {
      // Stopping: the publish, gpio and pulse I/O threads drain what is queued, then end.
      const std::int64_t deadline = monotonicNs() + 1'500'000'000;
      while (!top.pulseIo.done() && monotonicNs() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      if (!top.pulseIo.done()) {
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
    const hal::SourceHealth h = p.sources[d]->health();
    r.deviceLosses[d] = h.losses;
    r.deviceReopens[d] = h.reopens;
  }
  r.bootDevicesS = p.bootS[0];
  r.bootTrackerS = p.bootS[1];
  r.bootRestS = p.bootS[2];
  const PoseStageCounters pc = top.pose.counters();
  r.skippedAcquiring = pc.skippedAcquiring;
  r.skippedTracking = pc.skippedTracking;
  r.publishDrops = pc.publishDrops;
  r.masterAlone = top.pairing.counters().masterAlone;
  r.pairing = top.pairing.counters();
  r.decodeErrors = p.track->decodeErrors();
  r.transitions = sm.transitions();
  const TriggerStageCounters tc = p.triggers->counters();
  r.pulses = tc.pulses;
  r.pulsesInvalid = tc.invalidPoses;
  r.pulsesLost = tc.pulsesLost;
  r.stormEdges = tc.stormEdges;
  r.pulseLogFailures = top.pulseIo.counters().logFailures;
  const GpioStageCounters gc = top.gpio.counters();
  r.interlockRises = gc.interlockRises;
  r.interlockHighS = gc.interlockHighS;
  r.confirms = gc.confirms;
  r.confirmsWithoutPose = gc.confirmsWithoutPose;
  r.commandsAccepted = top.pulseIo.counters().commandsAccepted;
  r.commandsRefused = top.pulseIo.counters().commandsRefused;
  r.ddsSecure = p.publisher->secure();
  r.interlockLowAtExit = top.gpio.interlockLow();
  r.finalState = sm.state();
  if (p.igtl) {
    r.igtlPort = p.igtl->port();
    r.igtl = p.igtl->counters();
    r.igtlQueueDrops = top.igtl.queueDrops();
  }
  if (p.record) {
    r.recordDir = p.record->dir();
    r.record = p.record->counters();
  }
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

hal::DeviceConfig liveDeviceConfig(const SourceConfig& in, int role) {
  hal::DeviceConfig c;
  c.colorResolution = in.colorResolution;
  c.depthMode = in.depthMode;
  c.fps = in.fps;
  c.syncMode = role == 0 ? hal::WiredSyncMode::Master : hal::WiredSyncMode::Subordinate;
  c.subordinateDelayOffMasterUs = role == 0 ? 0 : in.subordinateDelayUs;
  return c;
}

core::Expected<ApplianceReport> runAppliance(const ApplianceConfig& cfg,
                                             const ApplianceHooks& hooks) {
  std::atomic<bool> localStop{false};
  std::atomic<bool>& stop = hooks.stop != nullptr ? *hooks.stop : localStop;
  const std::int64_t calledNs = monotonicNs();
  StateMachine sm(cfg.state);
  Parts parts;
  if (core::Status s = boot(cfg, hooks, sm, parts); !s.ok()) return s.error();
  if (stop.load()) {  // stopped during BOOT: nothing ran, nothing to report but that
    ApplianceReport report;
    report.finalState = sm.state();
    report.faultReason = "stopped during boot";
    report.interlockLowAtExit = true;  // never driven
    report.wallS = 1e-9;
    return report;
  }
  // From here a crash or a stop signal drives the interlock low from the signal handler.
  failsafe::arm(parts.interlock.get(), parts.heartbeat.get());
  struct Disarm {
    ~Disarm() { failsafe::disarm(); }
  } disarm;

  const std::int64_t startNs = monotonicNs();
  const double cpu0 = cpuSeconds();
  ApplianceReport report;
  // On the heap: the queues hold the pulse records of a stalled disk (about a megabyte).
  auto top = std::make_unique<Topology>(topologyParts(cfg, parts, sm),
                                        topologyConfig(cfg, hooks, parts), startNs);
  top->start();
  sdNotify("READY=1");
  supervise(*top, sm, parts.interlock.get(), stop, report);
  top->requestStop();
  top->join();
  (void)sm.applyRequests();  // a FAULT asked for while the track thread could not take it
  stop.store(true);

  report.wallS = static_cast<double>(monotonicNs() - startNs) * 1e-9;
  report.cpuCores = (cpuSeconds() - cpu0) / std::max(1e-9, report.wallS);
  fillReport(cfg, parts, *top, sm, report);
  if (const std::int64_t first = top->publish.firstValidNs(); first != 0)
    report.firstValidS = static_cast<double>(first - calledNs) * 1e-9;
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
      "nasion run: %llu TMS pulses (%llu without a valid pose, %llu lost, %llu pulse-log "
      "failures, %llu storm edges); interlock high %.1f s, %llu rises, %s at exit; final state "
      "%s%s%s\n",
      cfg.input.replayDir.empty() ? cfg.source.c_str() : cfg.input.replayDir.c_str(), r.poses,
      r.wallS, static_cast<double>(r.poses) / r.wallS,
      r.poses ? 100.0 * static_cast<double>(r.valid) / static_cast<double>(r.poses) : 0.0,
      r.latencyP50Ms, r.latencyP99Ms, r.latencyMaxMs, r.cpuCores, r.stageP50Ms[0], r.stageP99Ms[0],
      r.stageP50Ms[1], r.stageP99Ms[1], r.stageP50Ms[2], r.stageP99Ms[2], u(r.captureDrops[0]),
      u(r.captureDrops[1]), u(r.skippedTracking), u(r.skippedAcquiring), u(r.masterAlone),
      u(r.publishDrops), u(r.corruptBlocks[0]), u(r.corruptBlocks[1]), u(r.decodeErrors),
      u(r.pulses), u(r.pulsesInvalid), u(r.pulsesLost), u(r.pulseLogFailures), u(r.stormEdges),
      r.interlockHighS, u(r.interlockRises), r.interlockLowAtExit ? "low" : "HIGH",
      comms::toString(r.finalState), r.faultReason.empty() ? "" : ": ", r.faultReason.c_str());
  std::string s(buf, static_cast<std::size_t>(std::max(0, n)));
  n = std::snprintf(buf, sizeof buf,
                    "nasion run: DDS Security %s; %llu confirmations (%llu without a valid pose, "
                    "not taken); nasion/command: %llu accepted, %llu refused\n",
                    r.ddsSecure ? "on" : "off", u(r.confirms), u(r.confirmsWithoutPose),
                    u(r.commandsAccepted), u(r.commandsRefused));
  s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  s += "nasion run: pairing: " + hal::describePairing(r.pairing) + "\n";
  if (r.heapTrims > 0) {
    n = std::snprintf(buf, sizeof buf,
                      "nasion run: heap: free pages handed back %llu times (once a minute), the "
                      "longest %.2f ms\n",
                      u(r.heapTrims), r.heapTrimMaxMs);
    s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  }
  if (r.igtlPort != 0) {
    n = std::snprintf(buf, sizeof buf,
                      "nasion run: OpenIGTLink on port %u: %llu clients (%llu refused), %llu "
                      "TRANSFORM, %llu STATUS; dropped %llu slow, %llu bad, %llu poses queued "
                      "too late\n",
                      r.igtlPort, u(r.igtl.accepted), u(r.igtl.rejected), u(r.igtl.transforms),
                      u(r.igtl.statuses), u(r.igtl.slowDropped), u(r.igtl.protocolErrors),
                      u(r.igtlQueueDrops));
    s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  }
  n = std::snprintf(
      buf, sizeof buf,
      "nasion run: cold start: first valid pose %.2f s after the start (BOOT: devices "
      "%.2f s, models %.2f s, the rest %.2f s; then acquisition)\n",
      r.firstValidS, r.bootDevicesS, r.bootTrackerS, r.bootRestS);
  s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  if (r.deviceLosses[0] + r.deviceLosses[1] > 0) {
    n = std::snprintf(
        buf, sizeof buf,
        "nasion run: devices lost/reopened: master %llu/%llu, subordinate %llu/%llu\n",
        u(r.deviceLosses[0]), u(r.deviceReopens[0]), u(r.deviceLosses[1]), u(r.deviceReopens[1]));
    s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  }
  if (!r.recordDir.empty()) {
    n = std::snprintf(buf, sizeof buf,
                      "nasion run: recorded to %s: %llu/%llu captures (%llu/%llu the recorder "
                      "was behind for), %llu TMS pulses (%llu missed)%s%s\n",
                      r.recordDir.c_str(), u(r.record.written[0]), u(r.record.written[1]),
                      u(r.record.dropped[0]), u(r.record.dropped[1]), u(r.record.pulses),
                      u(r.record.pulsesMissed),
                      r.record.error.empty() ? "" : "; STOPPED: ", r.record.error.c_str());
    s.append(buf, static_cast<std::size_t>(std::max(0, n)));
  }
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
