// The YAML configuration (yaml-cpp, Debian libyaml-cpp-dev 0.7). Every key is known: a misspelt
// key is an error, not a silent default. Errors read "FILE:LINE:COL: key 'a.b': why".
#include "nasion/firmware/Config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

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

  // Calls f(key, value, dotted path) for each entry of a map; f returns false for an unknown key.
  core::Status map(const YAML::Node& n, const std::string& path,
                   const std::function<core::Status(const std::string&, const YAML::Node&,
                                                    const std::string&, bool&)>& f) const {
    if (n.IsNull()) return core::Ok{};
    if (!n.IsMap()) return error(n, path.empty() ? "(top level)" : path, "expected a mapping");
    for (auto it = n.begin(); it != n.end(); ++it) {
      if (!it->first.IsScalar()) return error(it->first, path, "keys must be plain words");
      const std::string key = it->first.Scalar();
      std::string full = path;
      if (!full.empty()) full += '.';
      full += key;
      bool known = true;
      core::Status s = f(key, it->second, full, known);
      if (!known) return error(it->first, full, "unknown key");
      if (!s.ok()) return s;
    }
    return core::Ok{};
  }

  core::Status text(const YAML::Node& n, const std::string& key, std::string& out) const {
    if (n.IsNull()) {
      out.clear();
      return core::Ok{};
    }
    if (!n.IsScalar()) return error(n, key, "expected a string");
    out = n.Scalar();
    return core::Ok{};
  }

  core::Status number(const YAML::Node& n, const std::string& key, double& out, double lo,
                      double hi) const {
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
      return error(n, key, "expected a number");
    if (v < lo || v > hi) {
      std::ostringstream o;
      o << v << " is outside [" << lo << ", " << hi << "]";
      return error(n, key, o.str());
    }
    out = v;
    return core::Ok{};
  }

  template <class Int>
  core::Status integer(const YAML::Node& n, const std::string& key, Int& out, double lo,
                       double hi) const {
    double v = 0;
    core::Status s = number(n, key, v, lo, hi);
    if (!s.ok()) return s;
    if (v != std::floor(v)) return error(n, key, "expected a whole number");
    out = static_cast<Int>(v);
    return core::Ok{};
  }

  core::Status boolean(const YAML::Node& n, const std::string& key, bool& out) const {
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, out))
      return error(n, key, "expected true or false");
    return core::Ok{};
  }

  // One of `names` (in order of the enum's values).
  template <class E, std::size_t N>
  core::Status choice(const YAML::Node& n, const std::string& key, E& out,
                      const char* const (&names)[N]) const {
    if (n.IsScalar()) {
      for (std::size_t i = 0; i < N; ++i) {
        if (n.Scalar() == names[i]) {
          out = static_cast<E>(i);
          return core::Ok{};
        }
      }
    }
    std::string list;
    for (std::size_t i = 0; i < N; ++i) list += (i ? ", " : "") + std::string(names[i]);
    return error(n, key, "expected one of " + list);
  }

 private:
  const std::string& m_name;
};

constexpr const char* kBackends[] = {"sim", "libgpiod", "none"};
constexpr const char* kEdges[] = {"rising", "falling", "both"};
constexpr const char* kTargetChecks[] = {"operator", "on-tracking"};

core::Status parseTracker(const Reader& r, const YAML::Node& n, ApplianceConfig& c) {
  track::TrackerConfig& t = c.tracker;
  return r.map(n, "tracker",
               [&](const std::string& k, const YAML::Node& v, const std::string& full,
                   bool& known) -> core::Status {
                 if (k == "method") {
                   std::string m;
                   if (auto s = r.text(v, full, m); !s.ok()) return s;
                   auto p = track::parseMethod(m);
                   if (!p.ok()) return r.error(v, full, p.error().message);
                   t.method = p.value();
                   return core::Ok{};
                 }
                 if (k == "landmarks") {
                   return r.choice(v, full, t.subset, landmarks::kSubsetNames);
                 }
                 if (k == "iterations") return r.integer(v, full, t.iterations, 1, 50);
                 if (k == "max_depth_points") return r.integer(v, full, t.maxDepthPoints, 0, 20000);
                 if (k == "landmark_sigma_px") return r.number(v, full, t.landmarkSigmaPx, 0.1, 50);
                 if (k == "depth_sigma_mm") return r.number(v, full, t.depthSigmaMm, 0.1, 50);
                 if (k == "max_coast_s") return r.number(v, full, t.maxCoastS, 0, 5);
                 if (k == "face_detector") {
                   static constexpr const char* kDetectors[] = {"hog", "blazeface"};
                   int d = 0;
                   if (auto st = r.choice(v, full, d, kDetectors); !st.ok()) return st;
                   c.blazeFace = d == 1;
                   return core::Ok{};
                 }
                 if (k == "filter") {
                   return r.map(v, full,
                                [&](const std::string& g, const YAML::Node& gv,
                                    const std::string& gf, bool& gk) -> core::Status {
                                  if (g == "enabled") return r.boolean(gv, gf, t.filter.enabled);
                                  if (g == "accel_mm_s2")
                                    return r.number(gv, gf, t.filter.accelMmPerS2, 10, 1e6);
                                  if (g == "accel_deg_s2")
                                    return r.number(gv, gf, t.filter.accelDegPerS2, 1, 1e6);
                                  gk = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "gates") {
                   return r.map(v, full,
                                [&](const std::string& g, const YAML::Node& gv,
                                    const std::string& gf, bool& gk) -> core::Status {
                                  if (g == "max_reproj_rms_px")
                                    return r.number(gv, gf, t.maxReprojRmsPx, 0.1, 100);
                                  if (g == "max_icp_rms_mm")
                                    return r.number(gv, gf, t.maxIcpRmsMm, 0.1, 100);
                                  if (g == "min_inlier_ratio")
                                    return r.number(gv, gf, t.minInlierRatio, 0, 1);
                                  if (g == "max_sigma_mm")
                                    return r.number(gv, gf, t.maxSigmaMm, 0.01, 100);
                                  if (g == "max_jump_mm")
                                    return r.number(gv, gf, t.maxJumpMm, 0.1, 1000);
                                  if (g == "max_jump_deg")
                                    return r.number(gv, gf, t.maxJumpDeg, 0.1, 180);
                                  gk = false;
                                  return core::Ok{};
                                });
                 }
                 known = false;
                 return core::Ok{};
               });
}

core::Status parseGpio(const Reader& r, const YAML::Node& n, GpioConfig& g) {
  return r.map(n, "gpio",
               [&](const std::string& k, const YAML::Node& v, const std::string& full,
                   bool& known) -> core::Status {
                 if (k == "backend") return r.choice(v, full, g.backend, kBackends);
                 if (k == "chip") return r.text(v, full, g.chip);
                 if (k == "pulse_log") return r.text(v, full, g.pulseLog);
                 if (k == "trigger") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "line") return r.text(av, af, g.triggerLine);
                                  if (a == "edge") return r.choice(av, af, g.trigger.edge, kEdges);
                                  if (a == "debounce_us") {
                                    double us = 0;
                                    if (auto s = r.number(av, af, us, 0, 100000); !s.ok()) return s;
                                    g.trigger.debounceNs = static_cast<std::int64_t>(us * 1000);
                                    return core::Ok{};
                                  }
                                  if (a == "storm_rate_hz")
                                    return r.number(av, af, g.trigger.stormRateHz, 10, 1e6);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "interlock") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "line") return r.text(av, af, g.interlockLine);
                                  if (a == "max_motion_mm")
                                    return r.number(av, af, g.interlock.maxMotionMm, 0.1, 50);
                                  if (a == "max_motion_deg")
                                    return r.number(av, af, g.interlock.maxMotionDeg, 0.1, 45);
                                  if (a == "target_check")
                                    return r.choice(av, af, g.targetCheck, kTargetChecks);
                                  if (a == "target_in_head_mm") {
                                    if (!av.IsSequence() || av.size() != 3)
                                      return r.error(av, af, "expected [x, y, z] in mm");
                                    for (std::size_t i = 0; i < 3; ++i) {
                                      double x = 0;
                                      if (auto s = r.number(av[i], af, x, -500, 500); !s.ok())
                                        return s;
                                      g.interlock.targetInHeadMm[static_cast<Eigen::Index>(i)] = x;
                                    }
                                    return core::Ok{};
                                  }
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "led") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "line") return r.text(av, af, g.ledLine);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 known = false;
                 return core::Ok{};
               });
}

core::Status parseRoot(const Reader& r, const YAML::Node& root, ApplianceConfig& c) {
  return r.map(root, "",
               [&](const std::string& k, const YAML::Node& v, const std::string& full,
                   bool& known) -> core::Status {
                 if (k == "board") return r.text(v, full, c.board);
                 if (k == "source") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "replay") return r.text(av, af, c.input.replayDir);
                                  if (a == "fast") return r.boolean(av, af, c.input.fast);
                                  if (a == "duration_s")
                                    return r.number(av, af, c.input.durationS, 0, 1e6);
                                  if (a == "master_serial")
                                    return r.text(av, af, c.input.masterSerial);
                                  if (a == "subordinate_serial")
                                    return r.text(av, af, c.input.subordinateSerial);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "calibration") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "rig") return r.text(av, af, c.rigPath);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "phm") return r.text(v, full, c.phmPath);
                 if (k == "tracker") return parseTracker(r, v, c);
                 if (k == "state") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "max_coast_s")
                                    return r.number(av, af, c.state.maxCoastS, 0, 5);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "dds") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "domain") return r.integer(av, af, c.ddsDomain, 0, 232);
                                  if (a == "profile") return r.text(av, af, c.ddsProfile);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "gpio") return parseGpio(r, v, c.gpio);
                 if (k == "output") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "poses_csv") return r.text(av, af, c.posesCsv);
                                  if (a == "live_view") return r.boolean(av, af, c.liveView);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 if (k == "watchdog") {
                   return r.map(v, full,
                                [&](const std::string& a, const YAML::Node& av,
                                    const std::string& af, bool& ak) -> core::Status {
                                  if (a == "stall_s") return r.number(av, af, c.stallS, 0.1, 60);
                                  ak = false;
                                  return core::Ok{};
                                });
                 }
                 known = false;
                 return core::Ok{};
               });
}

}  // namespace

ApplianceConfig replayDefaults(const std::string& dir) {
  ApplianceConfig c;
  c.source = "defaults";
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
  const Reader r(name);
  try {
    const YAML::Node root = YAML::Load(std::string(yaml));
    core::Status s = parseRoot(r, root, c);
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
  }
  if (!replay && c.input.fast)
    return core::makeError(n + ": key 'source.fast': only a replay can run faster than real time");
  if (c.gpio.backend == GpioBackendKind::Libgpiod && b->name == "loopback")
    return core::makeError(n +
                           ": key 'gpio.backend': the loopback board has no GPIO chip; use "
                           "'sim' or 'none'");
  const std::string lines[] = {
      c.gpio.triggerLine.empty() ? std::string(b->triggerLine) : c.gpio.triggerLine,
      c.gpio.interlockLine.empty() ? std::string(b->interlockLine) : c.gpio.interlockLine,
      c.gpio.ledLine.empty() ? std::string(b->ledLine) : c.gpio.ledLine};
  const char* keys[] = {"gpio.trigger.line", "gpio.interlock.line", "gpio.led.line"};
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      if (c.gpio.backend != GpioBackendKind::None && !lines[i].empty() && lines[i] == lines[j])
        return core::makeError(n + ": key '" + keys[j] + "': line '" + lines[j] +
                               "' is already the " + keys[i]);
    }
  }
  if (c.tracker.method != track::Method::Fused && live)
    return core::makeError(n +
                           ": key 'tracker.method': the box runs 'fused'; other methods are "
                           "for `nasion track` and the benchmarks");
  return core::Ok{};
}

}  // namespace nasion::firmware
