// nasion synth: synthetic Azure Kinect sessions with ground truth (issue 4;
// sim/README.md). Every realism parameter is an option; --help lists them with
// units and defaults.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::cli {

namespace {

using sim::SessionOptions;

struct Option {
  const char* name;
  const char* arg;
  const char* help;  // units and default
};

const Option kOptions[] = {
    {"--out", "DIR", "output session directory (required)"},
    {"--preset", "NAME", "facescan | protocol | random | still (default protocol)"},
    {"--subject", "N", "synthetic subject id, 0..9999 (default 0: the scan's own proportions)"},
    {"--seed", "S", "random seed of noise, drops and the random preset (default 1)"},
    {"--color", "RES", "color resolution: 720p | 1080p | 2160p (default 1080p)"},
    {"--distance-mm", "D", "nasion distance from the rig, 500..900 mm (default 700)"},
    {"--duration-s", "T", "session length in s (default 0: the preset's own length)"},
    {"--wall-mm", "Z", "wall behind the subject, mm from the rig (default 1600)"},
    {"--depth-noise-a-mm", "A", "depth noise sigma(z) = A + B (z/1 m)^2: A in mm (default 0.5)"},
    {"--depth-noise-b-mm", "B", "B in mm (default 0.5)"},
    {"--depth-skin-bias-mm", "MM", "ToF bias on skin and hair, mm (default 2.0)"},
    {"--depth-max-incidence-deg", "DEG", "invalid beyond this incidence angle (default 80)"},
    {"--flying-jump-mm", "MM", "depth edge threshold for flying pixels, mm (default 30)"},
    {"--flying-probability", "P", "probability an edge pixel flies, 0..1 (default 0.5)"},
    {"--depth-min-mm", "MM", "operating range minimum, mm (default 500)"},
    {"--depth-max-mm", "MM", "operating range maximum, mm (default 3860)"},
    {"--color-read-noise", "DN", "color read noise sigma, 8-bit DN (default 1.5)"},
    {"--color-shot-noise", "K", "color shot noise: sigma^2 = read^2 + K I (default 0.04)"},
    {"--exposure", "G", "exposure gain, (0, 4] (default 1.0)"},
    {"--jpeg-quality", "Q", "MJPEG quality 1..100 (default 90)"},
    {"--motion-blur-ms", "MS", "exposure time integrated for motion blur, ms (default 0: off)"},
    {"--occlusion", "S:D[:KIND]",
     "occluder from S for D seconds; KIND hand | operator (repeatable)"},
    {"--drop", "DEV:S:D",
     "drop DEV (master | subordinate) frames from S for D seconds (repeatable)"},
    {"--random-drops", "P", "probability of dropping each subordinate frame (default 0)"},
    {"--triggers", "T1,T2,...", "simulated TMS pulse times in s (default: every 2 s from 2 s)"},
    {"--reference", "", "also write reference.csv: an NDI-like marker tracker"},
    {"--reference-clock-offset-ms", "MS", "its clock offset, ms (default 1234.5)"},
    {"--reference-noise-mm", "MM", "its position noise RMS, mm (default 0.25)"},
    {"--reference-noise-deg", "DEG", "its orientation noise RMS, deg (default 0.1)"},
    {"--reference-rate-hz", "HZ", "its sample rate, Hz (default 20)"},
    {"--reference-drops", "P", "its lost-frame probability (default 0.00672)"},
    {"--head-scan", "FILE", "head scan .glb (default assets/head-scan/LeePerrySmith.glb)"},
    {"--face-photo", "FILE", "frontal face photograph (default: by subject id, see README)"},
    {"--annotation-out", "FILE", "also write the annotated frontal render of the scan (PGM)"},
    {"--quiet", "", "no progress output"},
};

void usage() {
  std::printf(
      "usage: nasion synth --out DIR [options]\n"
      "  Renders a synthetic session of two wired-sync Azure Kinects (master = left = S_ref,\n"
      "  355 mm baseline) looking at a moving synthetic subject: master.mkv, subordinate.mkv\n"
      "  (Azure Kinect recordings: MJPEG color, NFOV unbinned depth + IR, 30 fps),\n"
      "  truth.csv (ref_T_head per capture, Pose CSV), subject.phm, rig.json, session.json.\n"
      "  The same options and seed give byte-identical files.\n\noptions:\n");
  for (const Option& o : kOptions) std::printf("  %-28s %-10s %s\n", o.name, o.arg, o.help);
}

bool parseDouble(const std::string& opt, const std::string& text, double& out, std::string& err) {
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(out)) {
    err = opt + ": expected a number, got '" + text + "'";
    return false;
  }
  return true;
}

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

}  // namespace

int synthMain(int argc, char** argv) {
  SessionOptions o;
  sim::Assets assets = sim::defaultAssets();
  std::string annotationOut;
  bool quiet = false, triggersGiven = false;
  std::string err;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage();
      return 0;
    }
    const auto flag = [&](const char* name) { return a == name; };
    if (flag("--reference")) {
      o.reference = true;
      continue;
    }
    if (flag("--quiet")) {
      quiet = true;
      continue;
    }
    bool known = false;
    for (const Option& opt : kOptions) known = known || a == opt.name;
    if (!known) {
      std::fprintf(stderr, "nasion synth: unknown option '%s' (see --help)\n", a.c_str());
      return 2;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "nasion synth: %s: missing value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    double d = 0;
    const auto num = [&](double& field) {
      if (!parseDouble(a, v, d, err)) return false;
      field = d;
      return true;
    };
    bool ok = true;
    auto& s = o.sensor;
    if (flag("--out"))
      o.outDir = v;
    else if (flag("--preset")) {
      auto p = sim::parsePreset(v);
      if (!p.ok()) {
        err = p.error().message;
        ok = false;
      } else {
        o.preset = p.value();
      }
    } else if (flag("--subject") || flag("--seed") || flag("--jpeg-quality")) {
      ok = parseDouble(a, v, d, err) && d == std::floor(d) && d >= 0;
      if (!ok && err.empty()) {
        err = a;
        err += ": expected a non-negative integer, got '";
        err += v;
        err += "'";
      }
      if (ok) {
        if (flag("--subject"))
          o.subject = d > 1e6 ? -1 : static_cast<int>(d);
        else if (flag("--seed"))
          o.seed = static_cast<std::uint64_t>(d);
        else
          s.jpegQuality = d > 1000 ? -1 : static_cast<int>(d);
      }
    } else if (flag("--color")) {
      if (v == "720p")
        o.color = core::ColorResolution::R720p;
      else if (v == "1080p")
        o.color = core::ColorResolution::R1080p;
      else if (v == "2160p")
        o.color = core::ColorResolution::R2160p;
      else {
        err = "--color: expected 720p, 1080p or 2160p, got '" + v + "'";
        ok = false;
      }
    } else if (flag("--distance-mm"))
      ok = num(o.distanceMm);
    else if (flag("--duration-s"))
      ok = num(o.durationS);
    else if (flag("--wall-mm"))
      ok = num(o.wallMm);
    else if (flag("--depth-noise-a-mm"))
      ok = num(s.depthNoiseAMm);
    else if (flag("--depth-noise-b-mm"))
      ok = num(s.depthNoiseBMm);
    else if (flag("--depth-skin-bias-mm"))
      ok = num(s.depthSkinBiasMm);
    else if (flag("--depth-max-incidence-deg"))
      ok = num(s.depthMaxIncidenceDeg);
    else if (flag("--flying-jump-mm"))
      ok = num(s.flyingJumpMm);
    else if (flag("--flying-probability"))
      ok = num(s.flyingProbability);
    else if (flag("--depth-min-mm"))
      ok = num(s.depthMinMm);
    else if (flag("--depth-max-mm"))
      ok = num(s.depthMaxMm);
    else if (flag("--color-read-noise"))
      ok = num(s.colorReadNoise);
    else if (flag("--color-shot-noise"))
      ok = num(s.colorShotNoise);
    else if (flag("--exposure"))
      ok = num(s.exposure);
    else if (flag("--motion-blur-ms"))
      ok = num(s.motionBlurMs);
    else if (flag("--random-drops"))
      ok = num(o.randomDropProbability);
    else if (flag("--reference-clock-offset-ms"))
      ok = num(o.referenceClockOffsetMs);
    else if (flag("--reference-noise-mm"))
      ok = num(o.referenceNoiseMm);
    else if (flag("--reference-noise-deg"))
      ok = num(o.referenceNoiseDeg);
    else if (flag("--reference-rate-hz"))
      ok = num(o.referenceRateHz);
    else if (flag("--reference-drops"))
      ok = num(o.referenceDropProbability);
    else if (flag("--head-scan"))
      assets.headScan = v;
    else if (flag("--face-photo"))
      assets.facePhoto = v;
    else if (flag("--annotation-out"))
      annotationOut = v;
    else if (flag("--occlusion")) {
      const auto parts = split(v, ':');
      sim::Occlusion oc;
      ok = (parts.size() == 2 || parts.size() == 3) && parseDouble(a, parts[0], oc.startS, err) &&
           parseDouble(a, parts[1], oc.durationS, err);
      if (ok && parts.size() == 3) {
        if (parts[2] == "hand")
          oc.kind = sim::Occlusion::Kind::Hand;
        else if (parts[2] == "operator")
          oc.kind = sim::Occlusion::Kind::Operator;
        else
          ok = false;
      }
      if (!ok)
        err = "--occlusion: expected START_S:DURATION_S[:hand|operator], got '" + v + "'";
      else
        o.occlusions.push_back(oc);
    } else if (flag("--drop")) {
      const auto parts = split(v, ':');
      sim::DropWindow dw;
      ok = parts.size() == 3 && (parts[0] == "master" || parts[0] == "subordinate") &&
           parseDouble(a, parts[1], dw.startS, err) && parseDouble(a, parts[2], dw.durationS, err);
      dw.device = ok && parts[0] == "master" ? 0 : 1;
      if (!ok)
        err = "--drop: expected master|subordinate:START_S:DURATION_S, got '" + v + "'";
      else
        o.drops.push_back(dw);
    } else if (flag("--triggers")) {
      triggersGiven = true;
      for (const auto& p : split(v, ',')) {
        double t = 0;
        if (p.empty()) continue;
        if (!parseDouble(a, p, t, err)) {
          ok = false;
          break;
        }
        o.triggerTimesS.push_back(t);
      }
    }
    if (!ok) {
      std::fprintf(stderr, "nasion synth: %s\n", err.c_str());
      return 2;
    }
  }
  if (!triggersGiven) {
    const double len =
        o.durationS > 0 ? o.durationS : sim::Trajectory::make(o.preset, o.seed).naturalDurationS();
    for (double t = 2.0; t < len; t += 2.0) o.triggerTimesS.push_back(t);
  }
  if (auto v = sim::validate(o); !v.ok()) {
    std::fprintf(stderr, "nasion synth: %s\n", v.error().message.c_str());
    return 2;
  }

  const auto t0 = std::chrono::steady_clock::now();
  auto det = landmarks::Detector::create(assets.landmarkModel);
  if (!det.ok()) {
    std::fprintf(stderr, "nasion synth: %s\n", det.error().message.c_str());
    return 1;
  }
  auto bundle = sim::makeSubject(assets, o.subject, *det.value());
  if (!bundle.ok()) {
    std::fprintf(stderr, "nasion synth: %s\n", bundle.error().message.c_str());
    return 1;
  }
  if (!annotationOut.empty()) {
    auto scan = phm::loadGlb(assets.headScan);
    if (scan.ok()) {
      auto ann = sim::annotateScan(scan.value(), *det.value());
      if (ann.ok()) writePgm(ann->frontal, ann->scan.landmarkUv, annotationOut);
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::int64_t lastShown = -1;
  const auto progress = [&](const sim::Progress& p) {
    if (quiet) return;
    const std::int64_t pct = p.frames ? p.frame * 100 / p.frames : 100;
    if (pct == lastShown && p.frame != p.frames) return;
    lastShown = pct;
    std::fprintf(stderr, "\rnasion synth: frame %lld/%lld (%lld%%)",
                 static_cast<long long>(p.frame), static_cast<long long>(p.frames),
                 static_cast<long long>(pct));
    if (p.frame == p.frames) std::fprintf(stderr, "\n");
  };
  if (auto s = sim::writeSession(o, *bundle, progress); !s.ok()) {
    std::fprintf(stderr, "nasion synth: %s\n", s.error().message.c_str());
    return 1;
  }
  if (auto s = phm::savePhm(bundle->model, o.outDir + "/subject.phm"); !s.ok()) {
    std::fprintf(stderr, "nasion synth: %s\n", s.error().message.c_str());
    return 1;
  }
  const auto t2 = std::chrono::steady_clock::now();
  if (!quiet) {
    std::printf(
        "nasion synth: %s: subject %d, preset %s, %s; subject built in %.2f s, rendered in %.2f "
        "s\n",
        o.outDir.c_str(), o.subject, sim::toString(o.preset), core::toString(o.color),
        std::chrono::duration<double>(t1 - t0).count(),
        std::chrono::duration<double>(t2 - t1).count());
  }
  return 0;
}

}  // namespace nasion::cli
