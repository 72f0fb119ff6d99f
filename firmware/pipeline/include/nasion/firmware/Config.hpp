// The appliance's configuration: everything `nasion run` needs, from a YAML file
// (`nasion run --config FILE`, documented in firmware/README.md and board/*/nasion.yaml) or from
// the command line's defaults (`nasion run --replay DIR`). Parsing and validation name the file,
// the key and its line; nothing here touches a device.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "nasion/firmware/StateMachine.hpp"
#include "nasion/hal/gpio/Interlock.hpp"
#include "nasion/hal/gpio/Trigger.hpp"
#include "nasion/tracking/core/Calibration.hpp"
#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/track/Tracker.hpp"

namespace nasion::firmware {

enum class GpioBackendKind : std::uint8_t {
  Sim,       // simulated lines; a replay's TMS_TRIGGER track drives the trigger input
  Libgpiod,  // the board's GPIO chip through libgpiod
  None,      // no GPIO at all (no trigger, no interlock: the interlock is then absent, not high)
};

// When the interlock may first go high: the coil has been placed on target with the head at the
// current pose. `Operator`: only on the operator's confirmation (a clinical box); `OnTracking`:
// at the first valid pose after (re)acquisition (replays, demos, tests).
enum class TargetCheck : std::uint8_t { Operator, OnTracking };

struct SourceConfig {
  std::string replayDir;  // a recorded session; empty: live devices
  bool fast = false;      // replay as fast as possible instead of at the recorded timing
  double durationS = 0;   // stop after this much device time (0: the whole recording)
  bool loop = false;      // a replay starts again at its end, for ever (`nasion run --loop`, soak)
  std::string masterSerial, subordinateSerial;  // live: the devices and their roles
  // Live: the modes both devices are started in (a replay has its recording's).
  core::ColorResolution colorResolution = core::ColorResolution::R1080p;
  core::DepthMode depthMode = core::DepthMode::NfovUnbinned;
  int fps = 30;                  // 5, 15 or 30
  int subordinateDelayUs = 160;  // the subordinate's exposure after the master's, us
};

struct GpioConfig {
  GpioBackendKind backend = GpioBackendKind::Sim;
  std::string chip;                                 // empty: the board's
  std::string triggerLine, interlockLine, ledLine;  // empty: the board's
  std::string confirmLine;  // the operator's confirm input; empty: the board's (if it has one)
  hal::gpio::TriggerConfig trigger;
  hal::gpio::InterlockConfig interlock;
  TargetCheck targetCheck = TargetCheck::Operator;
  std::string pulseLog;  // the pulse log (hal/gpio/PulsePose.hpp); "{session}" in it is
                         // replaced by the session id; empty: none
};

// DDS Security (comms/README.md, "DDS Security"): the box's identity in a directory made by
// toolchain/make-dds-security.sh. With it on, only participants the CA signed take part, and the
// box reads nasion/command from those whose permissions allow it; with it off, commands are
// refused unless allowUnauthenticatedCommands.
struct DdsSecuritySettings {
  bool enabled = false;
  std::string dir;        // ca.pem, governance.p7s, permissions.p7s, <identity>.pem/.key
  std::string identity;   // empty: "box"
  std::string pluginDir;  // empty: where the build found Cyclone's plugins
};

// The OpenIGTLink server (comms/igtl): off unless enabled (a board's nasion.yaml or
// `nasion run --igtl-port`), so that replays and tests do not compete for port 18944.
struct IgtlSettings {
  bool enabled = false;
  std::uint32_t port = 18944;
  std::string targets;  // PHM named points, comma-separated: TRANSFORM <Name>ToReference each
};

// The appliance's tracker: the library's defaults, but its prediction lasts exactly as long as
// COASTING (one key, `state.max_coast_s`, sets both; validate() checks they agree).
inline track::TrackerConfig applianceTrackerDefaults() {
  track::TrackerConfig t;
  t.maxCoastS = StateConfig{}.maxCoastS;
  return t;
}

struct ApplianceConfig {
  std::string source;      // where the configuration came from (file name or "defaults")
  std::string configHash;  // FNV-1a 64 of the configuration's text ("fnv1a64:<hex>")
  std::string sessionId;   // the pulse log's session; empty: one made from the wall clock
  std::string board = "loopback";
  SourceConfig input;
  std::string rigPath;  // empty: <replay>/rig.json
  std::string phmPath;  // empty: <replay>/subject.phm
  track::TrackerConfig tracker = applianceTrackerDefaults();
  bool blazeFace = true;  // acquire with BlazeFace first (dlib HOG the fallback); false: HOG only
  StateConfig state;
  std::uint32_t ddsDomain = 0;
  std::string ddsProfile;  // Cyclone XML file; empty: the board's
  DdsSecuritySettings ddsSecurity;
  // With security off: take nasion/command from anyone on the network (a bench, a demo).
  bool allowUnauthenticatedCommands = false;
  IgtlSettings igtl;
  GpioConfig gpio;
  std::string posesCsv;   // every published pose; empty: none
  std::string recordDir;  // the session recorded alongside (RecordStage.hpp); empty: none
  bool liveView = true;   // the one-line terminal view
  double stallS = 2.0;    // a stage silent this long is stalled: FAULT
};

// Defaults for a replay of DIR on the loopback board: the simulated trigger, the interlock
// checked on tracking (there is no operator in a replay).
ApplianceConfig replayDefaults(const std::string& dir);

// Parses YAML text. `name` is used in messages ("FILE:LINE:COL: key 'a.b': why").
core::Expected<ApplianceConfig> parseConfig(std::string_view yaml, const std::string& name);
core::Expected<ApplianceConfig> loadConfig(const std::string& path);

// firmware/README.md's table of keys (Markdown: key, values, default, meaning), from the table the
// parser reads; `nasion run --print-config-keys` prints it and unit.firmware.config checks the
// README against it.
std::string configKeysMarkdown();

// FNV-1a 64 of a configuration's text, "fnv1a64:<16 hex digits>" (the pulse log's config_hash).
std::string fnv1a64(std::string_view text);

// Checks ranges and combinations (a source, a known board, lines named for libgpiod, ...).
core::Status validate(const ApplianceConfig& c);

}  // namespace nasion::firmware
