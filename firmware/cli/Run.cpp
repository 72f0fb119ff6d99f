// nasion run --config FILE | --replay SESSION_DIR [--fast] [--loop] [--poses-out POSES.csv]: the
// appliance (firmware/pipeline/Appliance.hpp). Options given on the command line override the
// configuration file's. SIGTERM and SIGINT stop it cleanly with the interlock low.
#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "Commands.hpp"
#include "nasion/firmware/Appliance.hpp"
#include "nasion/firmware/FailSafe.hpp"
#include "nasion/hal/camera/OpenSource.hpp"

namespace nasion::cli {

namespace {

std::atomic<bool> g_stop{false};

struct RunArgs {
  std::string configPath, replay, posesOut, ddsConfig, pulseLog, recordDir;
  bool fast = false, quiet = false, loop = false;
  CLI::Option* duration = nullptr;
  CLI::Option* domain = nullptr;
  CLI::Option* igtlPort = nullptr;
  double durationS = 0;
  std::uint32_t ddsDomain = 0, igtlPortNumber = 0;
};

int runAppliance(const RunArgs& a) {
  firmware::ApplianceConfig cfg;
  if (!a.configPath.empty()) {
    auto c = firmware::loadConfig(a.configPath);
    if (!c.ok()) {
      std::fprintf(stderr, "nasion run: %s\n", c.error().message.c_str());
      return 1;
    }
    cfg = std::move(c.value());
  } else {
    cfg = firmware::replayDefaults(a.replay);
  }
  if (a.fast) cfg.input.fast = true;
  if (a.loop) cfg.input.loop = true;
  if (a.quiet) cfg.liveView = false;
  if (!a.posesOut.empty()) cfg.posesCsv = a.posesOut;
  if (!a.ddsConfig.empty()) cfg.ddsProfile = a.ddsConfig;
  if (!a.pulseLog.empty()) cfg.gpio.pulseLog = a.pulseLog;
  if (!a.recordDir.empty()) cfg.recordDir = a.recordDir;
  if (a.domain->count() > 0) cfg.ddsDomain = a.ddsDomain;
  if (a.duration->count() > 0) cfg.input.durationS = a.durationS;
  if (a.igtlPort->count() > 0) {
    cfg.igtl.enabled = true;
    cfg.igtl.port = a.igtlPortNumber;
  }

  // A live rig on a box where libk4a does not load cannot run at all: say so before BOOT.
  if (!cfg.input.masterSerial.empty() || !cfg.input.subordinateSerial.empty()) {
    if (core::Status lib = hal::liveCapturesStatus(); !lib.ok()) {
      std::fprintf(stderr, "nasion run: %s: live cameras are not available: %s\n",
                   cfg.source.c_str(), lib.error().message.c_str());
      return 2;
    }
  }
  // SIGTERM, SIGINT, SIGHUP: interlock low from the handler, then an orderly end; a crash
  // (SIGSEGV, SIGBUS, SIGABRT, ...): interlock low, then the default action.
  firmware::failsafe::installHandlers(&g_stop);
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

}  // namespace

Run addRun(CLI::App& cmd) {
  auto a = std::make_shared<RunArgs>();
  cmd.footer(
      "The appliance. --config reads the YAML configuration documented in firmware/README.md\n"
      "(examples: board/*/nasion.yaml). --replay needs no file: a session directory (master.mkv,\n"
      "subordinate.mkv, rig.json, subject.phm) replayed on the loopback board with the simulated\n"
      "trigger driven by the recording's TMS_TRIGGER track, at the recorded timing\n"
      "(hardware-in-the-loop) or, with --fast, as fast as possible. Poses go on DDS\n"
      "(nasion/head_pose and its ROS 2 mirror), TMS pulses as nasion/trigger_event, the device\n"
      "status once a second and on every change; with --igtl-port, OpenIGTLink for 3D Slicer\n"
      "and PLUS\n"
      "(comms/igtl/README.md). Ends with a summary: poses, % valid, latency, drops,\n"
      "pulses, the interlock, and accuracy against truth.csv when the session has one.\n"
      "A live configuration (source.master_serial/subordinate_serial) loads libk4a at run time:\n"
      "the SDK's libk4a.so.1.4, or NASION_K4A_LIBRARY=PATH.\n"
      "Exit: 0 success, 1 bad input (the message names the file and key), 2 bad usage or no\n"
      "      libk4a for a live configuration,\n"
      "      3 a stage stalled (FAULT; systemd restarts the service).");
  CLI::Option_group* source = cmd.add_option_group("source", "what to run (one of)");
  source->add_option("--config", a->configPath, "the YAML configuration")->type_name("FILE");
  source->add_option("--replay", a->replay, "a session directory, on the defaults")
      ->type_name("SESSION_DIR");
  source->require_option(1);
  cmd.add_flag_callback(
      "--print-config-keys",
      [] {
        std::printf("%s", firmware::configKeysMarkdown().c_str());
        throw CLI::Success();
      },
      "print the configuration's keys (firmware/README.md's table) and exit");
  cmd.add_flag("--fast", a->fast, "replay as fast as possible (source.fast)");
  cmd.add_flag("--loop", a->loop,
               "replay the session again and again, later each time (soak tests; stop with "
               "SIGTERM or --duration-s)");
  cmd.add_option("--poses-out", a->posesOut,
                 "every published pose: Pose CSV, then state and latency_ms (output.poses_csv)")
      ->type_name("POSES.csv");
  cmd.add_flag("--quiet", a->quiet, "no live view (output.live_view: false)");
  a->domain = cmd.add_option("--domain", a->ddsDomain, "the DDS domain (dds.domain)")
                  ->type_name("D")
                  ->default_str("")
                  ->check(within(0, 232));
  cmd.add_option("--dds-config", a->ddsConfig, "the Cyclone DDS profile (dds.profile)")
      ->type_name("XML");
  a->duration = cmd.add_option("--duration-s", a->durationS,
                               "stop after this much recorded time, s (source.duration_s)")
                    ->type_name("T")
                    ->default_str("")
                    ->check(within(0, 1e9));
  cmd.add_option("--pulse-log", a->pulseLog, "CSV of every TMS pulse (gpio.pulse_log)")
      ->type_name("CSV");
  cmd.add_option("--record", a->recordDir,
                 "record the session alongside tracking, TMS pulses included, without delaying "
                 "it (output.record)")
      ->type_name("SESSION_DIR");
  a->igtlPort = cmd.add_option("--igtl-port", a->igtlPortNumber,
                               "serve OpenIGTLink on this TCP port (igtl.enabled, igtl.port; "
                               "18944 is the protocol's)")
                    ->type_name("N")
                    ->default_str("")
                    ->check(within(1, 65535));
  return [a] { return runAppliance(*a); };
}

}  // namespace nasion::cli
