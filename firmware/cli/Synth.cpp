// nasion synth: synthetic Azure Kinect sessions with ground truth (issue 4;
// sim/README.md). Every realism parameter is an option; --help lists them with
// units and defaults.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "nasion/sim/session/CalibrationSession.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::cli {

namespace {

using sim::SessionOptions;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string part;
  while (std::getline(ss, part, sep)) out.push_back(part);
  return out;
}

void writePgm(const landmarks::GrayImage& g,
              const std::array<Eigen::Vector2f, phm::kLandmarkCount>& pts,
              const std::string& path) {
  auto px = g.pixels;
  for (const auto& p : pts) {
    for (int d = -2; d <= 2; ++d) {
      for (const auto& [x, y] : {std::pair{static_cast<int>(p.x()) + d, static_cast<int>(p.y())},
                                 std::pair{static_cast<int>(p.x()), static_cast<int>(p.y()) + d}}) {
        if (x >= 0 && y >= 0 && x < g.width && y < g.height)
          px[static_cast<std::size_t>(y) * g.width + x] = 255;
      }
    }
  }
  std::ofstream f(path, std::ios::binary);
  f << "P5\n" << g.width << " " << g.height << "\n255\n";
  f.write(reinterpret_cast<const char*>(px.data()), static_cast<std::streamsize>(px.size()));
}

// START_S:DURATION_S[:hand|operator]
bool parseOcclusion(const std::string& v, sim::Occlusion& oc) {
  const auto parts = split(v, ':');
  if (parts.size() != 2 && parts.size() != 3) return false;
  if (!parseNumber(parts[0], oc.startS) || !parseNumber(parts[1], oc.durationS)) return false;
  if (parts.size() == 2) return true;
  if (parts[2] == "hand")
    oc.kind = sim::Occlusion::Kind::Hand;
  else if (parts[2] == "operator")
    oc.kind = sim::Occlusion::Kind::Operator;
  else
    return false;
  return true;
}

// master|subordinate:START_S:DURATION_S
bool parseDrop(const std::string& v, sim::DropWindow& dw) {
  const auto parts = split(v, ':');
  if (parts.size() != 3 || (parts[0] != "master" && parts[0] != "subordinate")) return false;
  dw.device = parts[0] == "master" ? 0 : 1;
  return parseNumber(parts[1], dw.startS) && parseNumber(parts[2], dw.durationS);
}

// T1,T2,... (empty items are skipped: "" is no pulse at all)
bool parseTimes(const std::string& v, std::vector<double>& out) {
  for (const auto& p : split(v, ',')) {
    double t = 0;
    if (p.empty()) continue;
    if (!parseNumber(p, t)) return false;
    out.push_back(t);
  }
  return true;
}

// A validator from one of the parsers above: the message says what was expected.
template <class T>
CLI::Validator parsedBy(bool (*parse)(const std::string&, T&), const char* expected) {
  return {[parse, expected](std::string& v) {
            T value{};
            return parse(v, value) ? std::string()
                                   : "expected " + std::string(expected) + ", got '" + v + "'";
          },
          ""};
}

constexpr std::pair<const char*, core::ColorResolution> kColors[] = {
    {"720p", core::ColorResolution::R720p},
    {"1080p", core::ColorResolution::R1080p},
    {"2160p", core::ColorResolution::R2160p}};

struct SynthArgs {
  SessionOptions o;
  sim::Assets assets = sim::defaultAssets();
  std::string preset = sim::toString(SessionOptions{}.preset);
  std::string color;
  std::vector<std::string> occlusions, drops;
  std::string triggers;
  std::string annotationOut;
  bool quiet = false;
  CLI::Option* triggersOption = nullptr;
  std::string board = calib::kDefaultBoard;  // --preset calibration
  std::string subordinatePose;
  std::string rigBump;
};

// TX,TY,TZ,RX,RY,RZ: mm, and a rotation vector in degrees.
bool parsePose(const std::string& v, core::Se3& pose) {
  const auto parts = split(v, ',');
  double x[6];
  if (parts.size() != 6) return false;
  for (std::size_t i = 0; i < 6; ++i) {
    if (!parseNumber(parts[i], x[i])) return false;
  }
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  pose = core::Se3(core::expSo3(core::Vec3(x[3], x[4], x[5]) * kDeg), core::Vec3(x[0], x[1], x[2]));
  return true;
}

// S:DEG:MM (DEG about the subordinate's vertical axis y, a turn on its mount; MM along its x
// axis) or S:RX,RY,RZ:TX,TY,TZ (a rotation vector in degrees, a shift in mm), in the
// subordinate's color frame.
bool parseRigBump(const std::string& v, SessionOptions::RigBump& b) {
  const auto parts = split(v, ':');
  if (parts.size() != 3 || !parseNumber(parts[0], b.atS)) return false;
  const auto rot = split(parts[1], ','), shift = split(parts[2], ',');
  if ((rot.size() != 1 && rot.size() != 3) || (shift.size() != 1 && shift.size() != 3))
    return false;
  double r[3] = {0, 0, 0}, t[3] = {0, 0, 0};
  for (std::size_t i = 0; i < rot.size(); ++i) {
    if (!parseNumber(rot[i], r[rot.size() == 1 ? 1 : i])) return false;
  }
  for (std::size_t i = 0; i < shift.size(); ++i) {
    if (!parseNumber(shift[i], t[i])) return false;
  }
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  b.sub_T_bumped =
      core::Se3(core::expSo3(core::Vec3(r[0], r[1], r[2]) * kDeg), core::Vec3(t[0], t[1], t[2]));
  return true;
}

bool parseBoard(const std::string& v, calib::BoardSpec& b) {
  auto r = calib::parseBoardSpec(v);
  if (r.ok()) b = r.value();
  return r.ok();
}

void addSessionOptions(CLI::App& cmd, SynthArgs& a) {
  SessionOptions& o = a.o;
  cmd.add_option("--out", o.outDir, "output session directory")->required()->type_name("DIR");
  cmd.add_option("--preset", a.preset,
                 "facescan | protocol | random | still | calibration (a board, no subject)")
      ->type_name("NAME");
  cmd.add_option("--board", a.board,
                 "the calibration preset's board: chessboard:COLSxROWS:SQUARE_MM or "
                 "charuco:COLSxROWS:SQUARE_MM:MARKER_MM[:DICT]")
      ->type_name("SPEC")
      ->check(parsedBy(parseBoard, "a board SPEC"));
  cmd.add_option("--subordinate-pose", a.subordinatePose,
                 "ref_T_sub of the rig: mm, and a rotation vector in degrees (default: the "
                 "study's rig, 355 mm baseline)")
      ->type_name("TX,TY,TZ,RX,RY,RZ")
      ->check(parsedBy(parsePose, "TX,TY,TZ,RX,RY,RZ (mm, deg)"));
  cmd.add_option("--rig-bump", a.rigBump,
                 "the cart bumped: from S seconds on the subordinate is turned by DEG about its "
                 "vertical axis and shifted by MM along its x axis (or by a rotation vector "
                 "RX,RY,RZ deg and TX,TY,TZ mm in its color frame); rig.json keeps the rig as "
                 "calibrated")
      ->type_name("S:DEG:MM")
      ->check(parsedBy(parseRigBump, "S:DEG:MM or S:RX,RY,RZ:TX,TY,TZ (s, deg, mm)"));
  cmd.add_option("--subject", o.subject, "synthetic subject id (0: the scan's own proportions)")
      ->type_name("N");
  cmd.add_option("--seed", o.seed, "random seed of noise, drops and the random preset")
      ->type_name("S");
  for (const auto& [name, res] : kColors) {
    if (res == o.color) a.color = name;
  }
  cmd.add_option("--color", a.color, "color resolution")
      ->type_name("RES")
      ->check(CLI::IsMember({"720p", "1080p", "2160p"}));
  cmd.add_option("--distance-mm", o.distanceMm, "nasion distance from the rig, 500..900 mm")
      ->type_name("D");
  cmd.add_option("--duration-s", o.durationS, "session length, s (0: the preset's own length)")
      ->type_name("T");
  cmd.add_option("--wall-mm", o.wallMm, "wall behind the subject, mm from the rig")->type_name("Z");
  cmd.add_option("--occlusion", a.occlusions,
                 "occluder from S for D seconds; KIND hand | operator (repeatable)")
      ->type_name("S:D[:KIND]")
      ->default_str("")
      ->check(parsedBy(parseOcclusion, "START_S:DURATION_S[:hand|operator]"));
  cmd.add_option("--drop", a.drops,
                 "drop DEV (master | subordinate) frames from S for D seconds (repeatable)")
      ->type_name("DEV:S:D")
      ->default_str("")
      ->check(parsedBy(parseDrop, "master|subordinate:START_S:DURATION_S"));
  cmd.add_option("--random-drops", o.randomDropProbability,
                 "probability of dropping each subordinate frame")
      ->type_name("P");
  a.triggersOption = cmd.add_option("--triggers", a.triggers,
                                    "simulated TMS pulse times in s (default: every 2 s from 2 s)")
                         ->type_name("T1,T2,...")
                         ->check(parsedBy(parseTimes, "seconds T1,T2,..."));
}

void addSensorOptions(CLI::App& cmd, sim::SensorOptions& s) {
  cmd.add_option("--depth-noise-a-mm", s.depthNoiseAMm,
                 "depth noise sigma(z) = A + B (z/1 m)^2: A in mm")
      ->type_name("A");
  cmd.add_option("--depth-noise-b-mm", s.depthNoiseBMm, "B in mm")->type_name("B");
  cmd.add_option("--depth-skin-bias-mm", s.depthSkinBiasMm, "ToF bias on skin and hair, mm")
      ->type_name("MM");
  cmd.add_option("--depth-max-incidence-deg", s.depthMaxIncidenceDeg,
                 "invalid beyond this incidence angle, deg")
      ->type_name("DEG");
  cmd.add_option("--flying-jump-mm", s.flyingJumpMm, "depth edge threshold for flying pixels, mm")
      ->type_name("MM");
  cmd.add_option("--flying-probability", s.flyingProbability,
                 "probability an edge pixel flies, 0..1")
      ->type_name("P");
  cmd.add_option("--depth-min-mm", s.depthMinMm, "operating range minimum, mm")->type_name("MM");
  cmd.add_option("--depth-max-mm", s.depthMaxMm, "operating range maximum, mm")->type_name("MM");
  cmd.add_option("--color-read-noise", s.colorReadNoise, "color read noise sigma, 8-bit DN")
      ->type_name("DN");
  cmd.add_option("--color-shot-noise", s.colorShotNoise, "color shot noise: sigma^2 = read^2 + K I")
      ->type_name("K");
  cmd.add_option("--exposure", s.exposure, "exposure gain, (0, 4]")->type_name("G");
  cmd.add_option("--jpeg-quality", s.jpegQuality, "MJPEG quality 1..100")->type_name("Q");
  cmd.add_option("--motion-blur-ms", s.motionBlurMs,
                 "exposure time integrated for motion blur, ms (0: off)")
      ->type_name("MS");
}

void addReferenceOptions(CLI::App& cmd, SynthArgs& a) {
  SessionOptions& o = a.o;
  cmd.add_flag("--reference", o.reference, "also write reference.csv: an NDI-like marker tracker");
  cmd.add_option("--reference-clock-offset-ms", o.referenceClockOffsetMs, "its clock offset, ms")
      ->type_name("MS");
  cmd.add_option("--reference-noise-mm", o.referenceNoiseMm, "its position noise RMS, mm")
      ->type_name("MM");
  cmd.add_option("--reference-noise-deg", o.referenceNoiseDeg, "its orientation noise RMS, deg")
      ->type_name("DEG");
  cmd.add_option("--reference-rate-hz", o.referenceRateHz, "its sample rate, Hz")->type_name("HZ");
  cmd.add_option("--reference-drops", o.referenceDropProbability, "its lost-frame probability")
      ->type_name("P");
  cmd.add_option("--head-scan", a.assets.headScan, "head scan .glb")->type_name("FILE");
  cmd.add_option("--face-photo", a.assets.facePhoto,
                 "frontal face photograph (default: by subject id, see README)")
      ->type_name("FILE");
  cmd.add_option("--annotation-out", a.annotationOut,
                 "also write the annotated frontal render of the scan (PGM)")
      ->type_name("FILE");
  cmd.add_flag("--quiet", a.quiet, "no progress output");
}

// The options' text turned into the session's values (the formats were checked while parsing;
// the preset's names are the synthetic world's).
core::Status resolve(SynthArgs& a) {
  SessionOptions& o = a.o;
  if (!a.subordinatePose.empty()) parsePose(a.subordinatePose, o.ref_T_sub.emplace());
  if (!a.rigBump.empty()) {
    // Assigned, not emplace(): clang 14 finds a nested struct with member initialisers not
    // default-constructible inside its class.
    o.rigBump = SessionOptions::RigBump{};
    parseRigBump(a.rigBump, *o.rigBump);
  }
  if (a.preset == "calibration") {
    if (o.rigBump) return core::makeError("--rig-bump: not with the calibration preset");
    for (const auto& [name, res] : kColors) {
      if (a.color == name) o.color = res;
    }
    for (const std::string& v : a.drops) parseDrop(v, o.drops.emplace_back());
    return core::Ok{};
  }
  auto preset = sim::parsePreset(a.preset);
  if (!preset.ok()) return preset.error();
  o.preset = preset.value();
  for (const auto& [name, res] : kColors) {
    if (a.color == name) o.color = res;
  }
  for (const std::string& v : a.occlusions) parseOcclusion(v, o.occlusions.emplace_back());
  for (const std::string& v : a.drops) parseDrop(v, o.drops.emplace_back());
  if (a.triggersOption->count() > 0) {
    parseTimes(a.triggers, o.triggerTimesS);
  } else {
    const double len =
        o.durationS > 0 ? o.durationS : sim::Trajectory::make(o.preset, o.seed).naturalDurationS();
    for (double t = 2.0; t < len; t += 2.0) o.triggerTimesS.push_back(t);
  }
  return core::Ok{};
}

int fail(const core::Error& e) {
  std::fprintf(stderr, "nasion synth: %s\n", e.message.c_str());
  return 1;
}

// A progress line on stderr, once per percent.
std::function<void(const sim::Progress&)> progressLine(bool quiet) {
  auto lastShown = std::make_shared<std::int64_t>(-1);
  return [quiet, lastShown](const sim::Progress& p) {
    if (quiet) return;
    const std::int64_t pct = p.frames ? p.frame * 100 / p.frames : 100;
    if (pct == *lastShown && p.frame != p.frames) return;
    *lastShown = pct;
    std::fprintf(stderr, "\rnasion synth: frame %lld/%lld (%lld%%)",
                 static_cast<long long>(p.frame), static_cast<long long>(p.frames),
                 static_cast<long long>(pct));
    if (p.frame == p.frames) std::fprintf(stderr, "\n");
  };
}

int runCalibrationSynth(SynthArgs& a) {
  sim::CalibrationSessionOptions co;
  co.session = a.o;
  parseBoard(a.board, co.board);
  const auto t0 = std::chrono::steady_clock::now();
  if (auto s = sim::writeCalibrationSession(co, progressLine(a.quiet)); !s.ok())
    return fail(s.error());
  if (!a.quiet) {
    std::printf("nasion synth: %s: calibration, board %s, %s; rendered in %.2f s\n",
                co.session.outDir.c_str(), calib::toString(co.board).c_str(),
                core::toString(co.session.color),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return 0;
}

int runSynth(SynthArgs& a) {
  if (auto r = resolve(a); !r.ok()) return usageError("synth", r.error().message);
  const SessionOptions& o = a.o;
  if (auto v = sim::validate(o); !v.ok()) return usageError("synth", v.error().message);
  if (a.preset == "calibration") return runCalibrationSynth(a);

  const auto t0 = std::chrono::steady_clock::now();
  auto det = landmarks::Detector::create(a.assets.landmarkModel);
  if (!det.ok()) return fail(det.error());
  auto bundle = sim::makeSubject(a.assets, o.subject, *det.value());
  if (!bundle.ok()) return fail(bundle.error());
  if (!a.annotationOut.empty()) {
    auto scan = phm::loadGlb(a.assets.headScan);
    if (scan.ok()) {
      auto ann = sim::annotateScan(scan.value(), *det.value());
      if (ann.ok()) writePgm(ann->frontal, ann->scan.landmarkUv, a.annotationOut);
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  const auto progress = progressLine(a.quiet);
  if (auto s = sim::writeSession(o, *bundle, progress); !s.ok()) return fail(s.error());
  if (auto s = phm::savePhm(bundle->model, o.outDir + "/subject.phm"); !s.ok())
    return fail(s.error());
  const auto t2 = std::chrono::steady_clock::now();
  if (!a.quiet) {
    std::printf(
        "nasion synth: %s: subject %d, preset %s, %s; subject built in %.2f s, rendered in %.2f "
        "s\n",
        o.outDir.c_str(), o.subject, sim::toString(o.preset), core::toString(o.color),
        std::chrono::duration<double>(t1 - t0).count(),
        std::chrono::duration<double>(t2 - t1).count());
  }
  return 0;
}

}  // namespace

Run addSynth(CLI::App& cmd) {
  auto a = std::make_shared<SynthArgs>();
  cmd.footer(
      "Renders a synthetic session of two wired-sync Azure Kinects (master = left = S_ref,\n"
      "355 mm baseline) looking at a moving synthetic subject: master.mkv, subordinate.mkv\n"
      "(Azure Kinect recordings: MJPEG color, NFOV unbinned depth + IR, 30 fps),\n"
      "truth.csv (ref_T_head per capture, Pose CSV), subject.phm, rig.json, session.json.\n"
      "The same options and seed give byte-identical files. Sources of the defaults:\n"
      "sim/README.md.");
  addSessionOptions(cmd, *a);
  addSensorOptions(cmd, a->o.sensor);
  addReferenceOptions(cmd, *a);
  return [a] { return runSynth(*a); };
}

}  // namespace nasion::cli
