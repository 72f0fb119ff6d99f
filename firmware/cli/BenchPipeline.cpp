// nasion bench pipeline: the appliance (firmware::runAppliance, every thread, DDS on loopback,
// the simulated GPIO) on a cached 1080p protocol session, twice: paced at the recorded 30 Hz
// (latency from the complete capture pair to the published HeadPose, drops, CPU) and as fast as
// possible (capture pairs per second). With --live, once on a live configuration of the session's
// devices through libk4a (the libk4a double serves the session): latency and the cold start's
// breakdown. Prints the figures beside the targets; never asserts on time.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "BenchSupport.hpp"
#include "nasion/firmware/Appliance.hpp"
#include "nasion/hal/camera/OpenSource.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"

namespace nasion::cli {

namespace {

// The session's recordings as the live rig a technician would configure: their serials, modes and
// subordinate delay (the double serves exactly these), the session's rig and head model.
core::Expected<firmware::ApplianceConfig> liveConfigOf(const std::string& session) {
  firmware::ApplianceConfig c = firmware::replayDefaults(session);
  c.input.replayDir.clear();
  auto m = hal::RecordedSource::open(session + "/master.mkv");
  if (!m.ok()) return m.error();
  auto s = hal::RecordedSource::open(session + "/subordinate.mkv");
  if (!s.ok()) return s.error();
  c.input.masterSerial = (*m)->info().device.serial;
  c.input.subordinateSerial = (*s)->info().device.serial;
  c.input.colorResolution = (*m)->info().config.colorResolution;
  c.input.depthMode = (*m)->info().config.depthMode;
  c.input.fps = (*m)->info().config.fps;
  c.input.subordinateDelayUs = static_cast<int>((*s)->info().config.subordinateDelayOffMasterUs);
  c.rigPath = session + "/rig.json";
  c.phmPath = session + "/subject.phm";
  c.source = "live rig of " + session;
  return c;
}

// Through libk4a: the appliance on the live configuration, paced by the devices. Latency runs
// from each capture's arrival on the host (libk4a hands it over) to the published HeadPose.
int benchLive(const std::string& session, double durationS) {
  if (core::Status lib = hal::liveCapturesStatus(); !lib.ok()) {
    std::fprintf(stderr, "nasion bench pipeline --live: %s\n", lib.error().message.c_str());
    return 2;
  }
  // The libk4a double serves the session itself (a real SDK ignores the variable).
  setenv("K4A_DOUBLE_DEVICES", session.c_str(), 0);
  auto c = liveConfigOf(session);
  if (!c.ok()) {
    std::fprintf(stderr, "nasion bench pipeline: %s\n", c.error().message.c_str());
    return 1;
  }
  // A device never ends: stop half a second before the session does (the double's recording then
  // goes quiet, which the appliance would take for a lost rig and, after watchdog.stall_s, FAULT).
  c->input.durationS = std::max(1.0, durationS - 0.5);
  c->liveView = false;
  c->ddsDomain = 79;
  auto r = firmware::runAppliance(*c);
  if (!r.ok()) {
    std::fprintf(stderr, "nasion bench pipeline --live: %s\n", r.error().message.c_str());
    return 1;
  }
  std::printf("%s", firmware::formatReport(*c, *r).c_str());
  std::printf(
      "\nnasion bench pipeline --live: two devices through libk4a (%s), %.0f s, this machine\n"
      "  %-52s %9s %10s\n"
      "  %-52s %6.1f ms %10s\n"
      "  %-52s %6.1f ms %10s\n"
      "  %-52s %7.2f s %10s\n"
      "  %-52s %7.2f s %10s\n"
      "  %-52s %7.2f s %10s\n"
      "  %-52s %7.2f s %10s\n"
      "  %-52s %9.2f %10s\n"
      "  %-52s %8.2f %% %10s\n",
      std::getenv("NASION_K4A_LIBRARY") ? std::getenv("NASION_K4A_LIBRARY") : "the SDK's",
      durationS, "figure", "measured", "target", "latency p50 (capture arrival -> HeadPose)",
      r->latencyP50Ms, "<= 12 ms", "latency p99", r->latencyP99Ms, "<= 25 ms",
      "cold start: first valid pose after the start", r->firstValidS, "<= 5 s",
      "  BOOT: devices opened and started", r->bootDevicesS, "-", "  BOOT: models loaded",
      r->bootTrackerS, "-", "  BOOT: DDS, GPIO, outputs", r->bootRestS, "-", "CPU (cores)",
      r->cpuCores, "<= 1", "valid poses",
      r->poses ? 100.0 * static_cast<double>(r->valid) / static_cast<double>(r->poses) : 0.0, "-");
  return r->exitCode;
}

}  // namespace

int benchPipeline(double durationS, const std::string& dir, bool live) {
  auto det = landmarks::Detector::create();
  if (!det.ok()) {
    std::fprintf(stderr, "nasion bench pipeline: %s\n", det.error().message.c_str());
    return 1;
  }
  auto session = protocolSession(dir, 0, durationS, *det.value());
  det.value().reset();  // the appliance loads its own
  if (!session.ok()) {
    std::fprintf(stderr, "nasion bench pipeline: %s\n", session.error().message.c_str());
    return 1;
  }
  if (live) return benchLive(*session, durationS);
  firmware::ApplianceReport r[2];
  for (int fast = 0; fast < 2; ++fast) {
    firmware::ApplianceConfig c = firmware::replayDefaults(*session);
    c.input.fast = fast == 1;
    c.liveView = false;
    c.ddsDomain = 79;
    std::fprintf(stderr, "nasion bench pipeline: %s replay of %s\n", fast ? "fast" : "paced",
                 session->c_str());
    auto out = firmware::runAppliance(c);
    if (!out.ok()) {
      std::fprintf(stderr, "nasion bench pipeline: %s\n", out.error().message.c_str());
      return 1;
    }
    r[fast] = *out;
    std::printf("%s", firmware::formatReport(c, r[fast]).c_str());
  }
  const auto u = [](std::uint64_t v) { return static_cast<unsigned long long>(v); };
  std::printf(
      "\nnasion bench pipeline: 1080p MJPEG + NFOV depth, two devices, %.0f s protocol, this "
      "machine\n"
      "  %-44s %12s %10s\n"
      "  %-44s %9.1f ms %10s\n"
      "  %-44s %9.1f ms %10s\n"
      "  %-44s %12llu %10s\n"
      "  %-44s %12llu %10s\n"
      "  %-44s %12.2f %10s\n"
      "  %-44s %12.1f %10s\n"
      "  %-44s %9.1f ms %10s\n"
      "  %-44s %9.1f ms %10s\n",
      durationS, "figure", "measured", "target", "paced 30 Hz: latency p50", r[0].latencyP50Ms,
      "<= 12 ms", "paced 30 Hz: latency p99", r[0].latencyP99Ms, "<= 25 ms",
      "paced 30 Hz: drops in steady state", u(r[0].steadyDrops()), "0",
      "paced 30 Hz: pairs skipped behind acquisition", u(r[0].skippedAcquiring), "-",
      "paced 30 Hz: CPU (cores)", r[0].cpuCores, "<= 1", "as fast as possible: capture pairs/s",
      static_cast<double>(r[1].poses) / r[1].wallS, ">= 60", "fast: track stage p50",
      r[1].stageP50Ms[1], "-", "fast: decode stage p50", r[1].stageP50Ms[0], "-");
  return 0;
}

}  // namespace nasion::cli
