// The YAML configuration (yaml-cpp, Debian libyaml-cpp-dev 0.7). One table (`keys()`) lists every
// key with where it goes in ApplianceConfig, its type and range, and one line of documentation;
// the parser, the range checks and firmware/README.md's table (`configKeysMarkdown`) all come from
// it. Every key is known: a misspelt key is an error, not a silent default. Errors read
// "FILE:LINE:COL: key 'a.b': why".
#include "nasion/firmware/Config.hpp"

#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <span>
#include <sstream>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "nasion/board/Board.hpp"

namespace nasion::firmware {

namespace {

// yaml-cpp parses flow collections recursively; a deeply nested input ("[[[[...") would exhaust
// the stack. No configuration nests more than a few levels, so deep input is refused up front.
constexpr int kMaxFlowDepth = 32;
constexpr std::size_t kMaxConfigBytes = 1 << 20;

bool tooDeep(std::string_view s, std::size_t& offset) {
  int depth = 0;
  char quote = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
      continue;
    }
    if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxFlowDepth) {
        offset = i;
        return true;
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return false;
}

// ---- The key table ----------------------------------------------------------------------------

// The field a chain of member pointers names: at<&ApplianceConfig::gpio, &GpioConfig::chip>(c).
template <auto... kMembers, class C>
constexpr auto& at(C& c) {
  return (c.*....*kMembers);
}

// A number in [lo, hi]; `whole`: it must be an integer. get and set convert between the value
// written and the field (gpio.trigger.debounce_us is kept in ns).
struct NumberKey {
  double lo, hi;
  bool whole;
  double (*get)(const ApplianceConfig&);
  void (*set)(ApplianceConfig&, double);
};
struct TextKey {
  std::string& (*ref)(ApplianceConfig&);
  const char* what;        // the values column: "a directory", "a file", ...
  const char* emptyMeans;  // the default column when the default is empty ("—": none)
};
struct FlagKey {
  bool& (*ref)(ApplianceConfig&);
};
// One of `names`, in the order of the field's enum values (or false, true for a bool).
struct ChoiceKey {
  std::span<const char* const> names;
  std::size_t (*get)(const ApplianceConfig&);
  void (*set)(ApplianceConfig&, std::size_t);
};
struct PointKey {  // [x, y, z], each in [lo, hi]
  double lo, hi;
  core::Vec3& (*ref)(ApplianceConfig&);
};

struct Key {
  const char* name;  // dotted path in the YAML file
  std::variant<NumberKey, TextKey, FlagKey, ChoiceKey, PointKey> kind;
  const char* doc;  // one line: what it means (units, what the default stands for)
};

template <auto... kMembers>
Key number(const char* name, double lo, double hi, const char* doc, bool whole = false) {
  return {
      name,
      NumberKey{lo, hi, whole,
                [](const ApplianceConfig& c) { return static_cast<double>(at<kMembers...>(c)); },
                [](ApplianceConfig& c, double v) {
                  auto& f = at<kMembers...>(c);
                  f = static_cast<std::remove_reference_t<decltype(f)>>(v);
                }},
      doc};
}
template <auto... kMembers>
Key integer(const char* name, double lo, double hi, const char* doc) {
  return number<kMembers...>(name, lo, hi, doc, true);
}
template <auto... kMembers>
Key text(const char* name, const char* what, const char* emptyMeans, const char* doc) {
  return {name,
          TextKey{[](ApplianceConfig& c) -> std::string& { return at<kMembers...>(c); }, what,
                  emptyMeans},
          doc};
}
template <auto... kMembers>
Key flag(const char* name, const char* doc) {
  return {name, FlagKey{[](ApplianceConfig& c) -> bool& { return at<kMembers...>(c); }}, doc};
}
template <auto... kMembers>
Key choice(const char* name, std::span<const char* const> names, const char* doc) {
  return {name,
          ChoiceKey{
              names,
              [](const ApplianceConfig& c) { return static_cast<std::size_t>(at<kMembers...>(c)); },
              [](ApplianceConfig& c, std::size_t i) {
                auto& f = at<kMembers...>(c);
                f = static_cast<std::remove_reference_t<decltype(f)>>(i);
              }},
          doc};
}

constexpr const char* kBackends[] = {"sim", "libgpiod", "none"};
constexpr const char* kEdges[] = {"rising", "falling", "both"};
constexpr const char* kTargetChecks[] = {"operator", "on-tracking"};
constexpr const char* kDetectors[] = {"hog", "blazeface"};      // ApplianceConfig::blazeFace
constexpr const char* kOnSuspect[] = {"degraded", "invalid"};   // RigCheckConfig::invalidate
constexpr const char* kRigReference[] = {"absolute", "start"};  // RigCheckConfig::sinceStart
constexpr const char* kRigStatistic[] = {"fits", "depth"};      // track::RigStatistic
// core::ColorResolution and core::DepthMode, in their order (the SDK's, without OFF).
constexpr const char* kResolutions[] = {"720p", "1080p", "1440p", "1536p", "2160p", "3072p"};
constexpr const char* kDepthModes[] = {"nfov-2x2binned", "nfov-unbinned", "wfov-2x2binned",
                                       "wfov-unbinned", "passive-ir"};

// track::Method's names in its enum's order (toString is not constexpr).
static_assert([] {
  for (std::size_t i = 0; i < std::size(track::kAllMethods); ++i)
    if (static_cast<std::size_t>(track::kAllMethods[i]) != i) return false;
  return true;
}());
const std::array<const char*, std::size(track::kAllMethods)>& methodNames() {
  static const auto names = [] {
    std::array<const char*, std::size(track::kAllMethods)> n{};
    for (std::size_t i = 0; i < n.size(); ++i) n[i] = track::toString(track::kAllMethods[i]);
    return n;
  }();
  return names;
}

using A = ApplianceConfig;
using T = track::TrackerConfig;
using G = GpioConfig;

// Every key, in the order of firmware/README.md's table. (Dynamically initialised: the method
// names come from track::toString.)
const Key kKeys[] = {
    text<&A::board>("board", nullptr, "—",
                    "the box: GPIO line names, thread CPUs, DDS profile (`board/README.md`)"),
    text<&A::input, &SourceConfig::replayDir>(
        "source.replay", "a directory", "—",
        "a session directory: master.mkv, subordinate.mkv, rig.json, subject.phm (relative "
        "to the working directory)"),
    flag<&A::input, &SourceConfig::fast>("source.fast",
                                         "replay as fast as possible (replays only)"),
    number<&A::input, &SourceConfig::durationS>("source.duration_s", 0, 1e6,
                                                "stop after this much recorded time, s (0: all)"),
    text<&A::input, &SourceConfig::masterSerial>("source.master_serial", "a serial", "—",
                                                 "a live rig's master device; not with `replay`"),
    text<&A::input, &SourceConfig::subordinateSerial>(
        "source.subordinate_serial", "a serial", "—",
        "a live rig's subordinate device (distinct from the master)"),
    choice<&A::input, &SourceConfig::colorResolution>("source.color_resolution", kResolutions,
                                                      "a live rig's colour mode (MJPEG)"),
    choice<&A::input, &SourceConfig::depthMode>("source.depth_mode", kDepthModes,
                                                "a live rig's depth mode"),
    integer<&A::input, &SourceConfig::fps>("source.fps", 5, 30,
                                           "a live rig's frame rate: 5, 15 or 30"),
    integer<&A::input, &SourceConfig::subordinateDelayUs>(
        "source.subordinate_delay_us", 0, 33333,
        "a live rig's subordinate exposure delay after the master (keeps the two depth lasers "
        "apart; at most one frame period)"),
    text<&A::rigPath>("calibration.rig", "a file", "`<replay>/rig.json`",
                      "the rig calibration: ref_T_sub"),
    text<&A::phmPath>("phm", "a file", "`<replay>/subject.phm`", "the personalized head model"),
    {"tracker.method",
     ChoiceKey{methodNames(), [](const A& c) { return static_cast<std::size_t>(c.tracker.method); },
               [](A& c, std::size_t i) { c.tracker.method = track::kAllMethods[i]; }},
     "the study's method (`tracking/track/README.md`); a live rig runs `fused` only"},
    choice<&A::tracker, &T::subset>("tracker.landmarks", landmarks::kSubsetNames,
                                    "the landmarks the tracker uses"),
    choice<&A::blazeFace>("tracker.face_detector", kDetectors,
                          "how the face is acquired: MediaPipe BlazeFace on OpenCV DNN, then "
                          "dlib's HOG if it finds nothing; or HOG alone"),
    integer<&A::tracker, &T::iterations>("tracker.iterations", 1, 50,
                                         "Gauss–Newton iterations per frame"),
    integer<&A::tracker, &T::maxDepthPoints>("tracker.max_depth_points", 0, 20000,
                                             "PHM face points per depth camera"),
    number<&A::tracker, &T::landmarkSigmaPx>("tracker.landmark_sigma_px", 0.1, 50,
                                             "landmark noise in the fused solve, 1080p pixels"),
    number<&A::tracker, &T::depthSigmaMm>("tracker.depth_sigma_mm", 0.1, 50,
                                          "point-to-plane noise in the fused solve, mm"),
    flag<&A::tracker, &T::filter, &filter::FilterConfig::enabled>(
        "tracker.filter.enabled",
        "the constant-velocity Kalman smoothing of the published pose "
        "(`tracking/filter`)"),
    number<&A::tracker, &T::filter, &filter::FilterConfig::accelMmPerS2>(
        "tracker.filter.accel_mm_s2", 10, 1e6,
        "its white-noise acceleration density, mm/s²/√Hz: smoothing against lag"),
    number<&A::tracker, &T::filter, &filter::FilterConfig::accelDegPerS2>(
        "tracker.filter.accel_deg_s2", 1, 1e6, "the same for rotation, deg/s²/√Hz"),
    number<&A::tracker, &T::maxReprojRmsPx>(
        "tracker.gates.max_reproj_rms_px", 0.1, 100,
        "landmark reprojection RMS, px (a pose failing any gate is published as not valid)"),
    number<&A::tracker, &T::maxIcpRmsMm>("tracker.gates.max_icp_rms_mm", 0.1, 100,
                                         "point-to-plane RMS, mm"),
    number<&A::tracker, &T::minInlierRatio>("tracker.gates.min_inlier_ratio", 0, 1,
                                            "fraction of depth points within the gate"),
    number<&A::tracker, &T::maxSigmaMm>("tracker.gates.max_sigma_mm", 0.01, 100,
                                        "1-σ position from the covariance, mm"),
    number<&A::tracker, &T::maxJumpMm>("tracker.gates.max_jump_mm", 0.1, 1000,
                                       "translation from the prediction, mm"),
    number<&A::tracker, &T::maxJumpDeg>("tracker.gates.max_jump_deg", 0.1, 180,
                                        "rotation from the prediction, deg"),
    flag<&A::tracker, &T::rigCheck, &track::RigCheckConfig::enabled>(
        "tracker.rig_check.enabled",
        "the online rig check: the head fitted to each camera alone, their disagreement over a "
        "sliding window (`tracking/track/README.md`)"),
    choice<&A::tracker, &T::rigCheck, &track::RigCheckConfig::invalidate>(
        "tracker.rig_check.on_suspect", kOnSuspect,
        "a rig that moved since calibration (CALIBRATION_SUSPECT): `invalid` poses (the "
        "interlock goes low) or `degraded` (valid, flagged)"),
    choice<&A::tracker, &T::rigCheck, &track::RigCheckConfig::sinceStart>(
        "tracker.rig_check.reference", kRigReference,
        "judge the disagreement's change since the check's first full window (`start`: a PHM's "
        "shape error does not move it) or the disagreement itself (`absolute`: an exact PHM only)"),
    choice<&A::tracker, &T::rigCheck, &track::RigCheckConfig::statistic>(
        "tracker.rig_check.statistic", kRigStatistic,
        "a sample: the two depth cameras' readings of the face aligned to each other (`depth`: "
        "the PHM's shape does not enter) or the head fitted to each camera alone (`fits`)"),
    number<&A::tracker, &T::rigCheck, &track::RigCheckConfig::maxDisplacementMm>(
        "tracker.rig_check.max_displacement_mm", 0.1, 50,
        "suspect beyond this displacement of the head by the cameras' disagreement, mm"),
    number<&A::tracker, &T::rigCheck, &track::RigCheckConfig::maxRotationDeg>(
        "tracker.rig_check.max_rotation_deg", 0.01, 10,
        "suspect beyond this rotation between the cameras' views of the head, deg"),
    number<&A::tracker, &T::rigCheck, &track::RigCheckConfig::windowS>(
        "tracker.rig_check.window_s", 0.5, 4, "the sliding window of the disagreement, s"),
    integer<&A::tracker, &T::rigCheck, &track::RigCheckConfig::everyFrames>(
        "tracker.rig_check.every_frames", 1, 30,
        "one pair of single-camera fits every N tracked frames"),
    // One setting for both ends of a brief loss: the tracker searches around its prediction
    // for as long as the state machine reports COASTING.
    {"state.max_coast_s",
     NumberKey{0, 5, false, [](const A& c) { return c.state.maxCoastS; },
               [](A& c, double v) { c.state.maxCoastS = c.tracker.maxCoastS = v; }},
     "COASTING (the tracker's prediction stands in) at most this long after the last valid "
     "pose, s; then LOST, and the tracker acquires again by detection"},
    integer<&A::ddsDomain>("dds.domain", 0, 232, "the DDS domain"),
    text<&A::ddsProfile>("dds.profile", "a file",
                         "`$CYCLONEDDS_URI`, else `/etc/nasion/cyclonedds.xml` installed, else "
                         "`board/<board>/cyclonedds.xml`",
                         "the Cyclone DDS XML profile"),
    flag<&A::ddsSecurity, &DdsSecuritySettings::enabled>(
        "dds.security.enabled",
        "DDS Security: authenticated participants, encrypted topics, signed permissions "
        "(`comms/README.md`, \"DDS Security\")"),
    text<&A::ddsSecurity, &DdsSecuritySettings::dir>(
        "dds.security.dir", "a directory", "—",
        "the CA, governance, permissions and identities (`toolchain/make-dds-security.sh`)"),
    text<&A::ddsSecurity, &DdsSecuritySettings::identity>(
        "dds.security.identity", "a name", "`box`",
        "this participant's certificate and key: `<dir>/<identity>.pem`, `.key`"),
    text<&A::ddsSecurity, &DdsSecuritySettings::pluginDir>(
        "dds.security.plugin_dir", "a directory", "where the build found them",
        "Cyclone's `libdds_security_{auth,ac,crypto}.so` (Debian: libddsc0debian's)"),
    flag<&A::allowUnauthenticatedCommands>(
        "dds.allow_unauthenticated_commands",
        "with security off, accept `nasion/command` from any participant (benches, demos; "
        "never on a clinical network)"),
    flag<&A::igtl, &IgtlSettings::enabled>(
        "igtl.enabled", "the OpenIGTLink server for 3D Slicer and PLUS (`comms/igtl/README.md`)"),
    integer<&A::igtl, &IgtlSettings::port>("igtl.port", 1, 65535,
                                           "its TCP port (18944 is OpenIGTLink's)"),
    text<&A::igtl, &IgtlSettings::targets>(
        "igtl.targets", "names", "—",
        "PHM named points, comma-separated (at most 8, 9 characters each), each sent as a "
        "TRANSFORM `<Name>ToReference`"),
    choice<&A::gpio, &G::backend>(
        "gpio.backend", kBackends,
        "`sim`: simulated lines (a replay's trigger track drives the trigger); `libgpiod`: the "
        "board's chip; `none`: no trigger, no interlock"),
    text<&A::gpio, &G::chip>("gpio.chip", "text", "the board's",
                             "libgpiod chip: name, number, label or path"),
    text<&A::gpio, &G::triggerLine>("gpio.trigger.line", "a line name", "the board's",
                                    "the TMS trigger input (lines distinct)"),
    choice<&A::gpio, &G::trigger, &hal::gpio::TriggerConfig::edge>("gpio.trigger.edge", kEdges,
                                                                   "the edge that is a pulse"),
    {"gpio.trigger.debounce_us",
     NumberKey{
         0, 100000, false,
         [](const A& c) { return static_cast<double>(c.gpio.trigger.debounceNs) / 1000; },
         [](A& c, double us) { c.gpio.trigger.debounceNs = static_cast<std::int64_t>(us * 1000); }},
     "edges closer than this to the last pulse are bounce, µs"},
    number<&A::gpio, &G::trigger, &hal::gpio::TriggerConfig::stormRateHz>(
        "gpio.trigger.storm_rate_hz", 10, 1e6,
        "above this sustained rate the line is storming (FAULT reported), Hz"),
    text<&A::gpio, &G::interlockLine>("gpio.interlock.line", "a line name", "the board's",
                                      "the interlock output"),
    choice<&A::gpio, &G::targetCheck>(
        "gpio.interlock.target_check", kTargetChecks,
        "`operator` (clinical: high only after the operator's confirmation) or `on-tracking` "
        "(the first valid pose after each acquisition; replays, demos)"),
    number<&A::gpio, &G::interlock, &hal::gpio::InterlockConfig::maxMotionMm>(
        "gpio.interlock.max_motion_mm", 0.1, 50, "motion of the target point since the check, mm"),
    number<&A::gpio, &G::interlock, &hal::gpio::InterlockConfig::maxMotionDeg>(
        "gpio.interlock.max_motion_deg", 0.1, 45, "rotation since the check, deg"),
    {"gpio.interlock.target_in_head_mm",
     PointKey{-500, 500, [](A& c) -> core::Vec3& { return c.gpio.interlock.targetInHeadMm; }},
     "the target point in S_head, mm"},
    text<&A::gpio, &G::confirmLine>(
        "gpio.confirm.line", "a line name", "the board's",
        "the operator's confirm input (button or foot pedal): each press (debounced 20 ms) "
        "confirms the coil on target (`target_check: operator`), logged in the pulse log"),
    text<&A::gpio, &G::ledLine>("gpio.led.line", "a line name", "the board's",
                                "the status LED output"),
    text<&A::gpio, &G::pulseLog>("gpio.pulse_log", "a file", "—",
                                 "the pulse log: each pulse's raw edge at once, then its pose, "
                                 "on disk before the next (`hal/gpio/PulsePose.hpp`); "
                                 "`{session}` in the name is replaced by the session id"),
    text<&A::sessionId>("session.id", "text", "the start time, UTC",
                        "the session the pulse log belongs to; a log of another session is "
                        "never appended to"),
    text<&A::posesCsv>("output.poses_csv", "a file", "—",
                       "every published pose (Pose CSV + `state`, `latency_ms`)"),
    text<&A::recordDir>("output.record", "a directory", "—",
                        "the session recorded alongside tracking (master.mkv with the TMS "
                        "pulses, subordinate.mkv, rig.json, subject.phm), replayable by "
                        "`nasion run --replay`; it never delays the tracker: a disk too slow "
                        "loses captures from the recording, counted"),
    flag<&A::liveView>("output.live_view", "the one-line terminal view"),
    number<&A::stallS>("watchdog.stall_s", 0.1, 60,
                       "heartbeat timeout per stage, s: a silent stage is a FAULT"),
};

std::span<const Key> keys() {
  return kKeys;
}

const Key* findKey(std::string_view name) {
  for (const Key& k : keys())
    if (name == k.name) return &k;
  return nullptr;
}

// A mapping that holds keys: "tracker", "tracker.gates", ...
bool isSection(std::string_view path) {
  for (const Key& k : keys()) {
    const std::string_view n = k.name;
    if (n.size() > path.size() && n.starts_with(path) && n[path.size()] == '.') return true;
  }
  return false;
}

std::string formatNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

// ---- The parser -------------------------------------------------------------------------------

class Reader {
 public:
  explicit Reader(const std::string& name) : m_name(name) {}

  core::Error error(const YAML::Node& n, const std::string& key, const std::string& why) const {
    const YAML::Mark m = n.Mark();
    std::ostringstream o;
    o << m_name;
    if (m.line >= 0) o << ':' << m.line + 1 << ':' << m.column + 1;
    o << ": key '" << key << "': " << why;
    return core::makeError(o.str());
  }

  // Every key seen, by its full name, with its line (1-based): yaml-cpp keeps a duplicate key in
  // the mapping and the last value would win silently. By full name, so that `gpio.backend:` and
  // `gpio: {backend: ...}` are the same key too.
  using Seen = std::vector<std::pair<std::string, int>>;

  // A mapping at `path` ("" for the top level): each entry is a key of the table or a section.
  core::Status section(const YAML::Node& n, const std::string& path, ApplianceConfig& c,
                       Seen& seen) const {
    if (n.IsNull()) return core::Ok{};
    if (!n.IsMap()) return error(n, path.empty() ? "(top level)" : path, "expected a mapping");
    for (auto it = n.begin(); it != n.end(); ++it) {
      if (!it->first.IsScalar()) return error(it->first, path, "keys must be plain words");
      const std::string full = path.empty() ? it->first.Scalar() : path + '.' + it->first.Scalar();
      const int line = it->first.Mark().line + 1;
      for (const auto& [key, first] : seen) {
        if (key == full) {
          return error(it->first, full,
                       "appears twice, on line " + std::to_string(first) + " and line " +
                           std::to_string(line));
        }
      }
      seen.emplace_back(full, line);
      core::Status s = core::Ok{};
      if (const Key* k = findKey(full)) {
        s = std::visit([&](const auto& kind) { return value(kind, it->second, full, c); }, k->kind);
      } else if (isSection(full)) {
        s = section(it->second, full, c, seen);
      } else {
        return error(it->first, full, "unknown key");
      }
      if (!s.ok()) return s;
    }
    return core::Ok{};
  }

 private:
  core::Status number(const YAML::Node& n, const std::string& key, double lo, double hi,
                      double& out) const {
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      return error(n, key, "expected a number");
    if (v < lo || v > hi)
      return error(
          n, key,
          formatNumber(v) + " is outside [" + formatNumber(lo) + ", " + formatNumber(hi) + "]");
    out = v;
    return core::Ok{};
  }

  core::Status value(const NumberKey& k, const YAML::Node& n, const std::string& key,
                     ApplianceConfig& c) const {
    double v = 0;
    if (auto s = number(n, key, k.lo, k.hi, v); !s.ok()) return s;
    if (k.whole && v != std::floor(v)) return error(n, key, "expected a whole number");
    k.set(c, v);
    return core::Ok{};
  }

  core::Status value(const TextKey& k, const YAML::Node& n, const std::string& key,
                     ApplianceConfig& c) const {
    if (n.IsNull()) {
      k.ref(c).clear();
      return core::Ok{};
    }
    if (!n.IsScalar()) return error(n, key, "expected a string");
    k.ref(c) = n.Scalar();
    return core::Ok{};
  }

  core::Status value(const FlagKey& k, const YAML::Node& n, const std::string& key,
                     ApplianceConfig& c) const {
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, k.ref(c)))
      return error(n, key, "expected true or false");
    return core::Ok{};
  }

  core::Status value(const ChoiceKey& k, const YAML::Node& n, const std::string& key,
                     ApplianceConfig& c) const {
    if (n.IsScalar()) {
      for (std::size_t i = 0; i < k.names.size(); ++i) {
        if (n.Scalar() == k.names[i]) {
          k.set(c, i);
          return core::Ok{};
        }
      }
    }
    std::string list;
    for (std::size_t i = 0; i < k.names.size(); ++i)
      list += (i ? ", " : "") + std::string(k.names[i]);
    return error(n, key, "expected one of " + list);
  }

  core::Status value(const PointKey& k, const YAML::Node& n, const std::string& key,
                     ApplianceConfig& c) const {
    if (!n.IsSequence() || n.size() != 3) return error(n, key, "expected [x, y, z] in mm");
    for (std::size_t i = 0; i < 3; ++i) {
      double x = 0;
      if (auto s = number(n[i], key, k.lo, k.hi, x); !s.ok()) return s;
      k.ref(c)[static_cast<Eigen::Index>(i)] = x;
    }
    return core::Ok{};
  }

  const std::string& m_name;
};

// ---- The README's table -----------------------------------------------------------------------

struct Columns {
  std::string values, def;
};

Columns columns(const NumberKey& k, const ApplianceConfig& d) {
  return {
      (k.whole ? "whole number, " : "number, ") + formatNumber(k.lo) + " .. " + formatNumber(k.hi),
      "`" + formatNumber(k.get(d)) + "`"};
}
Columns columns(const TextKey& k, ApplianceConfig& d) {
  std::string values = k.what != nullptr ? k.what : "";
  if (k.what == nullptr) {  // the board: one of the boards this build knows
    for (std::size_t i = 0; i < board::boardCount(); ++i)
      values += (i ? ", `" : "`") + std::string(board::boardAt(i).name) + "`";
  }
  const std::string& v = k.ref(d);
  return {values, v.empty() ? std::string(k.emptyMeans) : "`" + v + "`"};
}
Columns columns(const FlagKey& k, ApplianceConfig& d) {
  return {"`true`, `false`", k.ref(d) ? "`true`" : "`false`"};
}
Columns columns(const ChoiceKey& k, const ApplianceConfig& d) {
  std::string values;
  for (std::size_t i = 0; i < k.names.size(); ++i)
    values += (i ? ", `" : "`") + std::string(k.names[i]) + "`";
  return {values, "`" + std::string(k.names[k.get(d)]) + "`"};
}
Columns columns(const PointKey& k, ApplianceConfig& d) {
  const core::Vec3& p = k.ref(d);
  return {
      "[x, y, z], each " + formatNumber(k.lo) + " .. " + formatNumber(k.hi),
      "`[" + formatNumber(p.x()) + ", " + formatNumber(p.y()) + ", " + formatNumber(p.z()) + "]`"};
}

}  // namespace

std::string fnv1a64(std::string_view text) {
  std::uint64_t h = 14695981039346656037ull;
  for (const char ch : text) {
    h ^= static_cast<unsigned char>(ch);
    h *= 1099511628211ull;
  }
  char b[32];
  std::snprintf(b, sizeof b, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return b;
}

ApplianceConfig replayDefaults(const std::string& dir) {
  ApplianceConfig c;
  c.source = "defaults";
  c.configHash = fnv1a64("replay defaults: " + dir);
  c.input.replayDir = dir;
  c.gpio.backend = GpioBackendKind::Sim;
  c.gpio.targetCheck = TargetCheck::OnTracking;
  return c;
}

core::Expected<ApplianceConfig> parseConfig(std::string_view yaml, const std::string& name) {
  if (yaml.size() > kMaxConfigBytes) return core::makeError(name + ": larger than 1 MiB");
  std::size_t offset = 0;
  if (tooDeep(yaml, offset)) {
    return core::makeError(name + ": offset " + std::to_string(offset) + ": nested more than " +
                           std::to_string(kMaxFlowDepth) + " levels");
  }
  ApplianceConfig c;
  c.source = name;
  c.configHash = fnv1a64(yaml);
  const Reader r(name);
  try {
    const YAML::Node root = YAML::Load(std::string(yaml));
    Reader::Seen seen;
    core::Status s = r.section(root, "", c, seen);
    if (!s.ok()) return s.error();
  } catch (const YAML::Exception& e) {
    std::ostringstream o;
    o << name;
    if (e.mark.line >= 0) o << ':' << e.mark.line + 1 << ':' << e.mark.column + 1;
    o << ": " << e.msg;
    return core::makeError(o.str());
  } catch (const std::exception& e) {
    return core::makeError(name + ": " + e.what());
  }
  return c;
}

core::Expected<ApplianceConfig> loadConfig(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::makeError(path + ": cannot open");
  std::ostringstream text;
  text << f.rdbuf();
  return parseConfig(text.str(), path);
}

std::string configKeysMarkdown() {
  ApplianceConfig defaults;
  std::string out = "| key | values | default | meaning |\n|---|---|---|---|\n";
  for (const Key& k : keys()) {
    const Columns col =
        std::visit([&](const auto& kind) { return columns(kind, defaults); }, k.kind);
    out += "| `" + std::string(k.name) + "` | " + col.values + " | " + col.def + " | " + k.doc +
           " |\n";
  }
  return out;
}

core::Status validate(const ApplianceConfig& c) {
  const std::string& n = c.source;
  const board::BoardSpec* b = board::findBoard(c.board);
  if (b == nullptr) {
    std::string known;
    for (std::size_t i = 0; i < board::boardCount(); ++i)
      known += (i ? ", " : "") + std::string(board::boardAt(i).name);
    return core::makeError(n + ": key 'board': unknown board '" + c.board + "' (known: " + known +
                           ")");
  }
  const bool replay = !c.input.replayDir.empty();
  const bool live = !c.input.masterSerial.empty() || !c.input.subordinateSerial.empty();
  if (replay && live)
    return core::makeError(n + ": key 'source': give either 'replay' or the serials, not both");
  if (!replay && !live)
    return core::makeError(n +
                           ": key 'source': give 'replay' (a session directory) or "
                           "'master_serial' and 'subordinate_serial'");
  if (live) {
    if (c.input.masterSerial.empty() || c.input.subordinateSerial.empty())
      return core::makeError(n + ": key 'source': a live rig needs both serials");
    if (c.input.masterSerial == c.input.subordinateSerial)
      return core::makeError(n + ": key 'source.subordinate_serial': the same device as master");
    if (c.input.fps != 5 && c.input.fps != 15 && c.input.fps != 30)
      return core::makeError(n + ": key 'source.fps': " + std::to_string(c.input.fps) +
                             ": the Azure Kinect runs at 5, 15 or 30");
    if (c.input.subordinateDelayUs > 1'000'000 / c.input.fps)
      return core::makeError(n + ": key 'source.subordinate_delay_us': more than one frame period");
  }
  if (!replay && c.input.fast)
    return core::makeError(n + ": key 'source.fast': only a replay can run faster than real time");
  if (c.ddsSecurity.enabled && c.ddsSecurity.dir.empty())
    return core::makeError(n +
                           ": key 'dds.security.dir': DDS Security is enabled but no directory is "
                           "given (toolchain/make-dds-security.sh OUT_DIR makes one)");
  if (c.ddsSecurity.enabled && c.allowUnauthenticatedCommands)
    return core::makeError(n +
                           ": key 'dds.allow_unauthenticated_commands': with DDS Security on, "
                           "commands come from permitted participants only; remove it");
  if (c.gpio.backend == GpioBackendKind::Libgpiod && b->name == "loopback")
    return core::makeError(n +
                           ": key 'gpio.backend': the loopback board has no GPIO chip; use "
                           "'sim' or 'none'");
  const std::string lines[] = {
      c.gpio.triggerLine.empty() ? std::string(b->triggerLine) : c.gpio.triggerLine,
      c.gpio.interlockLine.empty() ? std::string(b->interlockLine) : c.gpio.interlockLine,
      c.gpio.ledLine.empty() ? std::string(b->ledLine) : c.gpio.ledLine};
  const char* lineKeys[] = {"gpio.trigger.line", "gpio.interlock.line", "gpio.led.line"};
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      if (c.gpio.backend != GpioBackendKind::None && !lines[i].empty() && lines[i] == lines[j])
        return core::makeError(n + ": key '" + lineKeys[j] + "': line '" + lines[j] +
                               "' is already the " + lineKeys[i]);
    }
  }
  if (c.tracker.method != track::Method::Fused && live)
    return core::makeError(n +
                           ": key 'tracker.method': the box runs 'fused'; other methods are "
                           "for `nasion track` and the benchmarks");
  if (c.tracker.maxCoastS != c.state.maxCoastS)
    return core::makeError(n +
                           ": key 'state.max_coast_s': the tracker's prediction and COASTING "
                           "must end together (set state.maxCoastS and tracker.maxCoastS alike)");
  return core::Ok{};
}

}  // namespace nasion::firmware
