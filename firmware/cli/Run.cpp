// nasion run --config FILE | --replay SESSION_DIR [--fast] [--poses-out POSES.csv]: the
// appliance (firmware/pipeline/Appliance.hpp). Options given on the command line override the
// configuration file's. SIGTERM and SIGINT stop it cleanly with the interlock low.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "Commands.hpp"
#include "nasion/firmware/Appliance.hpp"

namespace nasion::cli {

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int) {
  g_stop.store(true);
}

constexpr const char* kUsage =
    "usage: nasion run --config FILE [overrides]\n"
    "       nasion run --replay SESSION_DIR [--fast] [--poses-out POSES.csv] [overrides]\n"
    "  The appliance. --config reads the YAML configuration documented in firmware/README.md\n"
    "  (examples: board/*/nasion.yaml). --replay needs no file: a session directory (master.mkv,\n"
    "  subordinate.mkv, rig.json, subject.phm) replayed on the loopback board with the simulated\n"
    "  trigger driven by the recording's TMS_TRIGGER track, at the recorded timing\n"
    "  (hardware-in-the-loop) or, with --fast, as fast as possible. Poses go on DDS\n"
    "  (nasion/head_pose and its ROS 2 mirror), TMS pulses as nasion/trigger_event, the device\n"
    "  status on every state change. Ends with a summary: poses, %% valid, latency, drops,\n"
    "  pulses, the interlock, and accuracy against truth.csv when the session has one.\n"
    "  overrides: --domain D  --dds-config XML  --duration-s T  --pulse-log CSV  --quiet\n"
    "             (--quiet: no live view)\n"
    "  --print-config-keys: the configuration's keys (the table in firmware/README.md)\n"
    "  Exit: 0 success, 1 bad input (the message names the file and key), 2 bad usage,\n"
    "        3 a stage stalled (FAULT; systemd restarts the service).\n";

}  // namespace

int runMain(int argc, char** argv) {
  std::string configPath, replay, posesOut, ddsConfig, pulseLog;
  bool fast = false, quiet = false;
  double duration = -1;
  long domain = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool more = i + 1 < argc;
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    }
    if (a == "--print-config-keys") {
      std::printf("%s", firmware::configKeysMarkdown().c_str());
      return 0;
    }
    if (a == "--config" && more) {
      configPath = argv[++i];
    } else if (a == "--replay" && more) {
      replay = argv[++i];
    } else if (a == "--fast") {
      fast = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--poses-out" && more) {
      posesOut = argv[++i];
    } else if (a == "--dds-config" && more) {
      ddsConfig = argv[++i];
    } else if (a == "--pulse-log" && more) {
      pulseLog = argv[++i];
    } else if (a == "--domain" && more) {
      char* end = nullptr;
      domain = std::strtol(argv[++i], &end, 10);
      if (*end != '\0' || domain < 0 || domain > 232) {
        std::fprintf(stderr, "nasion run: --domain: expected 0..232, got '%s'\n", argv[i]);
        return 2;
      }
    } else if (a == "--duration-s" && more) {
      char* end = nullptr;
      duration = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(duration >= 0)) {
        std::fprintf(stderr, "nasion run: --duration-s: expected seconds >= 0, got '%s'\n",
                     argv[i]);
        return 2;
      }
    } else {
      std::fprintf(stderr, "nasion run: unknown option '%s'\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  if (configPath.empty() == replay.empty()) {
    std::fprintf(stderr, "nasion run: give --config FILE or --replay SESSION_DIR\n%s", kUsage);
    return 2;
  }
  firmware::ApplianceConfig cfg;
  if (!configPath.empty()) {
    auto c = firmware::loadConfig(configPath);
    if (!c.ok()) {
      std::fprintf(stderr, "nasion run: %s\n", c.error().message.c_str());
      return 1;
    }
    cfg = std::move(c.value());
  } else {
    cfg = firmware::replayDefaults(replay);
  }
  if (fast) cfg.input.fast = true;
  if (quiet) cfg.liveView = false;
  if (!posesOut.empty()) cfg.posesCsv = posesOut;
  if (!ddsConfig.empty()) cfg.ddsProfile = ddsConfig;
  if (!pulseLog.empty()) cfg.gpio.pulseLog = pulseLog;
  if (domain >= 0) cfg.ddsDomain = static_cast<std::uint32_t>(domain);
  if (duration >= 0) cfg.input.durationS = duration;

  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);
  firmware::ApplianceHooks hooks;
  hooks.stop = &g_stop;
  auto r = firmware::runAppliance(cfg, hooks);
  if (!r.ok()) {
    std::fprintf(stderr, "nasion run: %s\n", r.error().message.c_str());
    return 1;
  }
  std::printf("\n%s", firmware::formatReport(cfg, *r).c_str());
  return r->exitCode;
}

}  // namespace nasion::cli
