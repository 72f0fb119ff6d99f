// nasion bench pipeline: the appliance (firmware::runAppliance, every thread, DDS on loopback,
// the simulated GPIO) on a cached 1080p protocol session, twice: paced at the recorded 30 Hz
// (latency from the complete capture pair to the published HeadPose, drops, CPU) and as fast as
// possible (capture pairs per second). Prints the figures beside issue 8's targets; never
// asserts on time.
#include <cstdio>
#include <string>

#include "BenchSupport.hpp"
#include "nasion/firmware/Appliance.hpp"

namespace nasion::cli {

int benchPipeline(double durationS, const std::string& dir) {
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
