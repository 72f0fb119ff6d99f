// nasion bench robustness: the fused tracker over a sweep of conditions (issue 21): exposure,
// motion blur, distance, 720p/1080p, hand and operator occlusions, random subordinate drops, and
// the harsh case (all of them at once). Each condition is a synthetic session (generated once into
// --dir and reused) tracked by `nasion track`'s code (TrackSession, the one pairing); per
// condition: pairs tracked, valid %, landmark-backed % of valid (full TRACKING, not depth-only),
// time to the first valid pose, re-acquisition after an occlusion, RMSD, TMS target error and
// valid frames over 5 mm. A table on stdout and a CSV (--csv) for a plot. Heavy (minutes): not CI.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "TargetFigures.hpp"
#include "TrackSession.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/eval/Eval.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::cli {

namespace {

struct Condition {
  std::string name;
  std::function<void(sim::SessionOptions&)> edit;
  bool quick = false;  // in the reduced sweep (--quick)
};

// The nominal session every condition changes one thing of: 1080p, 700 mm, exposure 1, no blur,
// the random head motion, no occlusion, no drops.
std::vector<Condition> conditions(double durationS) {
  using O = sim::SessionOptions;
  std::vector<Condition> c;
  const auto add = [&](std::string name, std::function<void(O&)> edit, bool quick) {
    c.push_back({std::move(name), std::move(edit), quick});
  };
  add(
      "nominal", [](O&) {}, true);
  for (const double e : {0.3, 0.45, 0.7, 1.5})
    add(
        "exposure " + std::to_string(e).substr(0, 4), [e](O& o) { o.sensor.exposure = e; },
        e == 0.3 || e == 0.45);
  for (const double b : {4.0, 8.0, 12.0})
    add(
        "blur " + std::to_string(static_cast<int>(b)) + " ms",
        [b](O& o) { o.sensor.motionBlurMs = b; }, b == 8.0);
  for (const double d : {500.0, 600.0, 900.0})
    add(
        "distance " + std::to_string(static_cast<int>(d)) + " mm", [d](O& o) { o.distanceMm = d; },
        d != 600.0);
  add(
      "720p", [](O& o) { o.color = core::ColorResolution::R720p; }, false);
  for (const double d : {900.0, 500.0})
    add(
        "720p " + std::to_string(static_cast<int>(d)) + " mm",
        [d](O& o) {
          o.color = core::ColorResolution::R720p;
          o.distanceMm = d;
        },
        d == 900.0);
  add(
      "hand 1.5 s",
      [durationS](O& o) {
        o.occlusions.push_back({0.4 * durationS, 1.5, sim::Occlusion::Kind::Hand});
      },
      true);
  add(
      "operator",
      [durationS](O& o) {
        o.occlusions.push_back({0.4 * durationS, 1.0, sim::Occlusion::Kind::Operator});
      },
      false);
  for (const double p : {0.05, 0.10})
    add(
        "drops " + std::to_string(static_cast<int>(p * 100)) + " %",
        [p](O& o) { o.randomDropProbability = p; }, p == 0.10);
  return c;
}

// The harsh case: 720p at 900 mm, exposure 0.45, 8 ms blur, a hand for 1.5 s, 5 % of the
// subordinate's frames dropped, doubled depth noise; 20 s (the hand is 7.5 % of it).
Condition harsh() {
  return {"harsh (20 s)",
          [](sim::SessionOptions& o) {
            o.color = core::ColorResolution::R720p;
            o.distanceMm = 900;
            o.sensor.exposure = 0.45;
            o.sensor.motionBlurMs = 8;
            o.occlusions.push_back({8.0, 1.5, sim::Occlusion::Kind::Hand});
            o.randomDropProbability = 0.05;
            o.sensor.depthNoiseAMm *= 2;
            o.sensor.depthNoiseBMm *= 2;
            o.durationS = 20.0;
          },
          true};
}

struct Figures {
  std::string name;
  hal::PairingCounters pairing;
  std::size_t rows = 0, valid = 0, landmarkBacked = 0, tooNear = 0, over5 = 0;
  double firstPoseS = -1, reacquireS = -1;  // -1: never / no occlusion
  double rmsdMm = 0, rmsdDeg = 0, failurePct = 0, targetMedianMm = 0, targetP95Mm = 0;
  double trackMsP50 = 0;
};

std::string slug(const std::string& name) {
  std::string s;
  for (const char ch : name) s += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '-';
  return s;
}

// Splits a CSV line into its fields.
std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> f;
  std::size_t a = 0;
  for (;;) {
    const std::size_t b = line.find(',', a);
    f.push_back(line.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) return f;
    a = b + 1;
  }
}

bool fail(const std::string& message) {
  std::fprintf(stderr, "nasion bench robustness: %s\n", message.c_str());
  return false;
}

bool run(const Condition& c, const std::string& dir, double durationS, int subjectId,
         landmarks::Detector& det, Figures& out) {
  sim::SessionOptions o;
  o.preset = sim::Preset::Random;
  o.subject = subjectId;
  o.seed = 300 + static_cast<std::uint64_t>(subjectId);
  o.durationS = durationS;
  c.edit(o);
  o.outDir = dir + "/robustness-s" + std::to_string(subjectId) + "-" +
             std::to_string(static_cast<int>(o.durationS * 10)) + "-" + slug(c.name);
  if (!std::filesystem::exists(o.outDir + "/subject.phm")) {
    std::fprintf(stderr, "nasion bench robustness: generating %s\n", o.outDir.c_str());
    auto subject = sim::makeSubject(sim::defaultAssets(), subjectId, det);
    if (!subject.ok()) return fail(subject.error().message);
    if (auto s = sim::writeSession(o, *subject); !s.ok()) return fail(s.error().message);
    if (auto s = phm::savePhm(subject->model, o.outDir + "/subject.phm"); !s.ok())
      return fail(s.error().message);
  }
  TrackSessionOptions to;
  to.sessionDir = o.outDir;
  std::string csv;
  TrackSummary summary;
  if (auto s = trackSession(to, csv, &summary); !s.ok()) return fail(s.error().message);
  const std::string posesPath = o.outDir + "/poses-fused.csv";
  std::ofstream(posesPath) << csv;

  Figures& f = out;
  f.name = c.name;
  f.pairing = summary.pairing;
  f.trackMsP50 = summary.totalMsP50;
  // Per row: time, valid, degraded (the `nasion track` CSV: degraded is column 17).
  std::int64_t t0 = -1;
  const double occlEnd =
      o.occlusions.empty() ? -1 : o.occlusions[0].startS + o.occlusions[0].durationS;
  std::size_t start = csv.find('\n') + 1;
  while (start < csv.size()) {
    const std::size_t end = csv.find('\n', start);
    const std::vector<std::string> r = fields(csv.substr(start, end - start));
    start = end == std::string::npos ? csv.size() : end + 1;
    if (r.size() < 18) continue;
    const std::int64_t t = std::stoll(r[0]);
    if (t0 < 0) t0 = t;
    const double s = static_cast<double>(t - t0) * 1e-6;
    ++f.rows;
    const unsigned long degraded = std::stoul(r[17]);
    f.tooNear += (degraded & track::kDepthOutOfRange) != 0;
    if (r[2] != "1") continue;
    ++f.valid;
    const bool landmarks = (degraded & track::kLandmarksUnusable) == 0;
    f.landmarkBacked += landmarks;
    if (f.firstPoseS < 0) f.firstPoseS = s;
    if (occlEnd >= 0 && f.reacquireS < 0 && s >= occlEnd && landmarks) f.reacquireS = s - occlEnd;
  }
  auto est = eval::loadSamples(posesPath);
  auto truth = eval::loadSamples(o.outDir + "/truth.csv");
  auto model = phm::loadPhm(o.outDir + "/subject.phm");
  if (!est.ok()) return fail(est.error().message);
  if (!truth.ok()) return fail(truth.error().message);
  if (!model.ok()) return fail(model.error().message);
  const eval::Report rep = eval::compare(*est, *truth);
  f.rmsdMm = rep.overall.translationRmsdMm;
  f.rmsdDeg = rep.overall.rotationRmsdDeg;
  f.failurePct = rep.overall.failureRatePct;
  f.over5 = static_cast<std::size_t>(std::count_if(rep.translationErrorMm.begin(),
                                                   rep.translationErrorMm.end(),
                                                   [](double e) { return e > 5.0; }));
  auto target = targetFigures(&*model, *model, *est, *truth);
  if (target.ok()) {
    f.targetMedianMm = target->report.all.medianMm;
    f.targetP95Mm = target->report.all.p95Mm;
    f.over5 = std::max(f.over5, target->report.framesOver5Mm);
  }
  return true;
}

double pct(std::size_t a, std::size_t b) {
  return b ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : 0.0;
}

}  // namespace

int benchRobustness(double durationS, const std::string& dir, bool quick, int subjectId,
                    const std::string& csvPath, const std::string& only) {
  auto det =
      landmarks::Detector::create(landmarks::kDefaultModel, landmarks::defaultBlazeFaceModel());
  if (!det.ok()) return fail(det.error().message) ? 0 : 1;
  std::filesystem::create_directories(dir);
  std::vector<Condition> list = conditions(durationS);
  list.push_back(harsh());
  std::vector<Figures> rows;
  for (const Condition& c : list) {
    if (quick && !c.quick) continue;
    if (!only.empty() && c.name.find(only) == std::string::npos) continue;
    Figures f;
    if (!run(c, dir, durationS, subjectId, **det, f)) return 1;
    rows.push_back(f);
    std::fprintf(stderr, "  %s: %zu rows, %.1f %% valid, %.1f %% landmark-backed\n", f.name.c_str(),
                 f.rows, pct(f.valid, f.rows), pct(f.landmarkBacked, f.valid));
  }
  std::printf(
      "nasion bench robustness: fused, subject %d, %.0f s sessions (the harsh case 20 s), "
      "random motion; targets: first pose <= 0.5 s, re-acquisition <= 0.3 s, landmark-backed "
      ">= 90 %% of valid (exposure >= 0.45, blur <= 8 ms), harsh: failures <= 10 %%, RMSD <= 1.0 "
      "mm, 0 valid > 5 mm\n",
      subjectId, durationS);
  std::printf("%-16s %6s %6s %6s %6s %7s %7s %7s %7s %7s %6s %7s %7s %7s %6s %6s\n", "condition",
              "pairs", "alone", "rows", "valid%", "lmk%", "near%", "first", "reacq", "rmsd", "deg",
              "fail%", "tgt50", "tgt95", ">5mm", "ms50");
  std::string out =
      "condition,pairs_formed,master_alone,subordinate_alone,rows,valid_pct,landmark_backed_pct,"
      "too_near_pct,first_pose_s,reacquire_s,rmsd_mm,rmsd_deg,failure_pct,target_median_mm,target_"
      "p95_mm,"
      "valid_over_5mm,track_ms_p50\n";
  char line[512];
  for (const Figures& f : rows) {
    std::printf(
        "%-16s %6llu %6llu %6zu %6.1f %7.1f %7.1f %7.3f %7.3f %7.3f %6.3f %7.2f %7.3f %7.3f %6zu "
        "%6.1f\n",
        f.name.c_str(), static_cast<unsigned long long>(f.pairing.pairs),
        static_cast<unsigned long long>(f.pairing.masterAlone), f.rows, pct(f.valid, f.rows),
        pct(f.landmarkBacked, f.valid), pct(f.tooNear, f.rows), f.firstPoseS, f.reacquireS,
        f.rmsdMm, f.rmsdDeg, f.failurePct, f.targetMedianMm, f.targetP95Mm, f.over5, f.trackMsP50);
    std::snprintf(
        line, sizeof line,
        "%s,%llu,%llu,%llu,%zu,%.2f,%.2f,%.2f,%.3f,%.3f,%.4f,%.4f,%.3f,%.4f,%.4f,%zu,%.2f\n",
        f.name.c_str(), static_cast<unsigned long long>(f.pairing.pairs),
        static_cast<unsigned long long>(f.pairing.masterAlone),
        static_cast<unsigned long long>(f.pairing.unmatchedSubordinate), f.rows,
        pct(f.valid, f.rows), pct(f.landmarkBacked, f.valid), pct(f.tooNear, f.rows), f.firstPoseS,
        f.reacquireS, f.rmsdMm, f.rmsdDeg, f.failurePct, f.targetMedianMm, f.targetP95Mm, f.over5,
        f.trackMsP50);
    out += line;
  }
  std::printf(
      "(first: s from the first capture to the first valid pose; reacq: s from the "
      "occlusion's end to the first landmark-backed pose, -1 without one; near: rows whose face "
      "the depth cameras barely measured (nearer than their range), not valid; rmsd against "
      "truth.csv; tgt: TMS target error, mm; ms50: decode + track per pair, median)\n");
  if (!csvPath.empty()) {
    std::ofstream(csvPath) << out;
    std::printf("nasion bench robustness: CSV in %s\n", csvPath.c_str());
  }
  return 0;
}

}  // namespace nasion::cli
