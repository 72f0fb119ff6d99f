// nasion bench accuracy: every method on synthetic protocol sessions of several subjects (cached
// between runs), with the exact PHM and with a PHM perturbed by a smooth 1.5 mm RMS shape error
// (phm::perturbShape: its rigid part removed).
// Prints a table shaped like the study's Table II (statistics in log space, back-transformed)
// and writes JSON.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "TargetFigures.hpp"
#include "TrackSession.hpp"
#include "nasion/firmware/session/Calibrate.hpp"
#include "nasion/firmware/session/Session.hpp"
#include "nasion/sim/session/CalibrationSession.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/core/Rig.hpp"
#include "nasion/tracking/eval/Eval.hpp"
#include "nasion/tracking/phm/Perturb.hpp"

namespace nasion::cli {

namespace {

// The floor a PHM's shape error sets whatever the tracker: an oracle depth fit with a perfect
// sensor. At each true pose, the face points of the model that the two depth cameras see (facing
// the camera at under the sensor's 80 deg incidence) are fitted point-to-plane to the true surface,
// correspondences known, linearised: what ICP converges to with no noise, no bias and no gate. Its
// pose is the truth composed with that fit (the model's head frame as the data place it).
std::vector<eval::Sample> oraclePoses(const phm::HeadModel& exact, const phm::HeadModel& model,
                                      const core::RigCalibration& rig,
                                      const std::vector<eval::Sample>& truth) {
  const core::Vec3 cams[2] = {rig.ref_T_masterDepth().translation(),
                              rig.ref_T_subDepth().translation()};
  const double cosMax = std::cos(80.0 * std::numbers::pi / 180.0);
  std::vector<eval::Sample> out;
  out.reserve(truth.size());
  for (const eval::Sample& s : truth) {
    eval::Sample o = s;
    if (s.valid) {
      core::Mat6 A = core::Mat6::Zero();
      core::Vec6 b = core::Vec6::Zero();
      const core::Se3 head_T_ref = s.pose.inverse();
      for (const core::Vec3& cam : cams) {
        const core::Vec3 c = head_T_ref * cam;
        for (std::size_t i = 0; i < exact.vertices.size(); ++i) {
          if (i >= exact.faceMask.size() || !exact.faceMask[i]) continue;
          const core::Vec3 p = exact.vertices[i].cast<double>(),
                           n = exact.normals[i].cast<double>();
          if (n.dot((c - p).normalized()) < cosMax) continue;
          // r = n.(p' + t + w x p - p): d r / d(t, w) = (n, p x n).
          core::Vec6 J;
          J << n, p.cross(n);
          A += J * J.transpose();
          b += J * n.dot(model.vertices[i].cast<double>() - p);
        }
      }
      const Eigen::LDLT<core::Mat6> ldlt(A);
      if (ldlt.info() == Eigen::Success) o.pose = s.pose * core::Se3::exp(-ldlt.solve(b));
    }
    out.push_back(o);
  }
  return out;
}

// One item of the JSON's "runs" (a leading comma unless it is the first).
std::string runJson(bool first, int subject, const char* method, const char* phmKind,
                    const eval::Report& r, const eval::Report& ra) {
  char item[384];
  std::snprintf(item, sizeof item,
                "%s{\"subject\":%d,\"method\":\"%s\",\"phm\":\"%s\",\"translation_rmsd_mm\":%"
                ".4f,\"rotation_rmsd_deg\":%.4f,\"failure_rate_pct\":%.4f,\"aligned_"
                "translation_rmsd_mm\":%.4f,\"aligned_rotation_rmsd_deg\":%.4f}",
                first ? "" : ",", subject, method, phmKind, r.overall.translationRmsdMm,
                r.overall.rotationRmsdDeg, r.overall.failureRatePct, ra.overall.translationRmsdMm,
                ra.overall.rotationRmsdDeg);
  return item;
}

struct Stats {
  double mean = 0, median = 0, q1 = 0, q3 = 0;
};
// Log-space statistics, back-transformed (the study's Table II): geometric mean, median, IQR.
Stats logStats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  for (double& x : v) x = std::log(std::max(x, 1e-6));
  std::sort(v.begin(), v.end());
  double m = 0;
  for (double x : v) m += x;
  const auto q = [&](double f) {
    return std::exp(v[std::min(v.size() - 1, static_cast<std::size_t>(std::lround(
                                                 f * static_cast<double>(v.size() - 1))))]);
  };
  s.mean = std::exp(m / static_cast<double>(v.size()));
  s.median = q(0.5);
  s.q1 = q(0.25);
  s.q3 = q(0.75);
  return s;
}
Stats plainStats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  const auto q = [&](double f) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(
                                        std::lround(f * static_cast<double>(v.size() - 1))))];
  };
  for (double x : v) s.mean += x / static_cast<double>(v.size());
  s.median = q(0.5);
  s.q1 = q(0.25);
  s.q3 = q(0.75);
  return s;
}

// Per-DoF medians over subjects: key "method/phm" -> segment -> {translation, rotation} lists.
using DofTable = std::map<std::string, std::map<std::string, std::array<std::vector<double>, 2>>>;

constexpr const char* kDofs[] = {"sway", "surge", "heave", "roll", "pitch", "yaw"};

double medianOf(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Two panels (translation, rotation), a group of bars per DoF, one bar per method, log scale.
void writeDofPlot(const DofTable& t, const std::string& path) {
  static constexpr const char* kColors[] = {"#1b9e77", "#d95f02", "#7570b3", "#e7298a",
                                            "#66a61e", "#e6ab02", "#a6761d", "#666666",
                                            "#1f78b4", "#b2df8a", "#fb9a99"};
  const int W = 980, H = 640, left = 60, top = 40, panelH = 240;
  std::ofstream f(path);
  f << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
    << "' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' "
       "fill='white'/>\n<text x='"
    << left
    << "' y='20' font-size='14'>Per-DoF RMSD, median over subjects (aligned as the "
       "study; log scale)</text>\n";
  const double lo = std::log10(0.02), hi = std::log10(50.0);
  const std::size_t methods = t.size();
  const double groupW = (W - left - 200) / 6.0,
               barW = groupW * 0.8 / static_cast<double>(std::max<std::size_t>(1, methods));
  for (int panel = 0; panel < 2; ++panel) {
    const double y0 = top + panel * (panelH + 60);
    f << "<text x='" << left << "' y='" << y0 - 6 << "'>"
      << (panel == 0 ? "translation RMSD (mm)" : "rotation RMSD (deg)") << "</text>\n";
    for (const double v : {0.1, 1.0, 10.0}) {
      const double y = y0 + panelH * (1 - (std::log10(v) - lo) / (hi - lo));
      f << "<line x1='" << left << "' x2='" << W - 200 << "' y1='" << y << "' y2='" << y
        << "' stroke='#ddd'/><text x='" << left - 30 << "' y='" << y + 4 << "'>" << v
        << "</text>\n";
    }
    for (int d = 0; d < 6; ++d) {
      const double gx = left + d * groupW;
      f << "<text x='" << gx + groupW * 0.3 << "' y='" << y0 + panelH + 14 << "'>" << kDofs[d]
        << "</text>\n";
      std::size_t k = 0;
      for (const auto& [key, segs] : t) {
        const auto it = segs.find(kDofs[d]);
        const double v =
            it == segs.end() ? 0 : medianOf(it->second[static_cast<std::size_t>(panel)]);
        if (v > 0) {
          const double h = panelH * std::clamp((std::log10(v) - lo) / (hi - lo), 0.0, 1.0);
          f << "<rect x='" << gx + static_cast<double>(k) * barW << "' y='" << y0 + panelH - h
            << "' width='" << barW * 0.9 << "' height='" << h << "' fill='"
            << kColors[k % std::size(kColors)] << "'><title>" << key << " " << kDofs[d] << ": " << v
            << "</title></rect>\n";
        }
        ++k;
      }
    }
  }
  std::size_t k = 0;
  for (const auto& [key, segs] : t) {
    const double y = top + 14.0 * static_cast<double>(k);
    f << "<rect x='" << W - 185 << "' y='" << y << "' width='10' height='10' fill='"
      << kColors[k % std::size(kColors)] << "'/><text x='" << W - 170 << "' y='" << y + 9 << "'>"
      << key << "</text>\n";
    ++k;
  }
  f << "</svg>\n";
}

}  // namespace

core::Expected<std::string> protocolSession(const std::string& dir, int id, double durationS,
                                            landmarks::Detector& det) {
  char name[64];
  std::snprintf(name, sizeof name, "/protocol-s%02d-%gs", id, durationS);
  const std::string session = dir + name;
  if (std::filesystem::exists(session + "/subject.phm")) return session;
  std::fprintf(stderr, "nasion bench: generating %s\n", session.c_str());
  auto subject = sim::makeSubject(sim::defaultAssets(), id, det);
  if (!subject.ok()) return subject.error();
  sim::SessionOptions o;
  o.outDir = session;
  o.preset = sim::Preset::Protocol;
  o.subject = id;
  o.seed = 100 + static_cast<std::uint64_t>(id);
  o.durationS = durationS;
  for (double t = 2.0; t < durationS; t += 2.0) o.triggerTimesS.push_back(t);  // 0.5 Hz rTMS
  if (auto s = sim::writeSession(o, *subject); !s.ok()) return s.error();
  // Written last: its presence marks a complete cached session.
  if (auto s = phm::savePhm(subject->model, session + "/subject.phm"); !s.ok()) return s.error();
  return session;
}

namespace {

bool usesPhm(track::Method m) {
  return m == track::Method::Fused || m == track::Method::StereoPhm ||
         m == track::Method::MonoPhm || m == track::Method::DepthPhm;
}

// What `nasion bench accuracy` gathers over the subjects: per run key ("method/phm") the
// per-subject figures, the per-DoF errors, and the JSON's items.
class AccuracyRun {
 public:
  // calibratedRig: a rig.json to track the fused rows with again (empty: none).
  AccuracyRun(const AccuracyOptions& o, std::string calibratedRig)
      : m_subjects(o.subjects),
        m_durationS(o.durationS),
        m_dir(o.dir),
        m_reuse(o.reuse),
        m_fusedOnly(o.fusedOnly),
        m_calibratedRig(std::move(calibratedRig)) {}

  // Tracks subject `id`'s cached session with every method (exact and perturbed PHM) and adds
  // the results; errors are printed.
  bool subject(int id, landmarks::Detector& det, bool discardRecordings);
  void writeJson() const;
  void printTable() const;
  // The fused rows with the calibrated rig against the true rig's, subject by subject.
  void printCalibratedRigChange() const;

 private:
  struct Acc {
    std::vector<double> t, r, f, ta, ra;
    std::vector<double> targetMedian, targetP95, targetMax;  // TMS target error, mm
  };
  void record(int id, const std::string& key, const char* method, const char* phmKind,
              const eval::Report& r, const eval::Report& ra, const TargetFigures* target);
  // rigPath: the rig to track with (empty: the session's own, the truth).
  bool method(int id, const std::string& session, track::Method m, const phm::HeadModel& exact,
              const phm::HeadModel* perturbed, const std::vector<eval::Sample>& truth,
              const std::string& rigPath = {});

  int m_subjects;
  double m_durationS;
  std::string m_dir;
  bool m_reuse, m_fusedOnly;
  std::string m_calibratedRig;
  std::map<std::string, Acc> m_acc;  // "method/phm"
  DofTable m_dof;
  std::string m_runs, m_rigid;  // the JSON's "runs" and "perturbed_phm" items
};

void AccuracyRun::record(int id, const std::string& key, const char* method, const char* phmKind,
                         const eval::Report& r, const eval::Report& ra,
                         const TargetFigures* target) {
  Acc& a = m_acc[key];
  if (target) {
    a.targetMedian.push_back(target->report.all.medianMm);
    a.targetP95.push_back(target->report.all.p95Mm);
    a.targetMax.push_back(target->report.all.maxMm);
  }
  a.t.push_back(r.overall.translationRmsdMm);
  a.r.push_back(r.overall.rotationRmsdDeg);
  a.f.push_back(r.overall.failureRatePct);
  a.ta.push_back(ra.overall.translationRmsdMm);
  a.ra.push_back(ra.overall.rotationRmsdDeg);
  m_runs += runJson(m_runs.empty(), id, method, phmKind, r, ra);
  if (target) {
    m_runs.pop_back();  // the closing brace: the target error joins the item
    m_runs += ",\"target_error\":" + targetJson(*target) + "}";
  }
}

bool AccuracyRun::method(int id, const std::string& session, track::Method m,
                         const phm::HeadModel& exact, const phm::HeadModel* perturbedModel,
                         const std::vector<eval::Sample>& truth, const std::string& rigPath) {
  const bool perturbed = perturbedModel != nullptr;
  const bool calibrated = !rigPath.empty();
  TrackSessionOptions to;
  to.sessionDir = session;
  to.phmPath = perturbed ? session + "/perturbed.phm" : std::string();
  to.rigPath = rigPath;
  to.config.method = m;
  const std::string out = session + "/poses-" + track::toString(m) +
                          (perturbed ? "-perturbed" : "") + (calibrated ? "-calibrated-rig" : "") +
                          ".csv";
  if (!m_reuse || !std::filesystem::exists(out)) {
    std::string csv;
    if (auto s = trackSession(to, csv, nullptr); !s.ok()) {
      std::fprintf(stderr, "nasion bench accuracy: %s\n", s.error().message.c_str());
      return false;
    }
    std::ofstream(out) << csv;
  }
  auto est = eval::loadSamples(out);
  if (!est.ok()) {
    std::fprintf(stderr, "nasion bench accuracy: %s\n", est.error().message.c_str());
    return false;
  }
  const eval::Report r = eval::compare(*est, truth);
  // As the study compared with its NDI reference: after the spatial alignment, which absorbs a
  // constant offset between the model's head frame and the true one (what a PHM built from a
  // face scan has, and what registration to the MRI removes in use).
  const auto aligned = eval::compareAligned(*est, truth, 100.0);
  if (!aligned.ok()) {
    std::fprintf(stderr, "nasion bench accuracy: %s\n", aligned.error().message.c_str());
    return false;
  }
  const eval::Report& ra = *aligned;
  const bool phm = usesPhm(m);
  const std::string key = std::string(track::toString(m)) +
                          (phm ? (perturbed ? "/perturbed" : "/exact") : "/-") +
                          (calibrated ? "/calibrated-rig" : "");
  for (const eval::DofErrors& d : ra.perDof) {
    if (d.errors.valid == 0) continue;
    m_dof[key][d.segment][0].push_back(d.errors.translationRmsdMm);
    m_dof[key][d.segment][1].push_back(d.errors.rotationRmsdDeg);
  }
  // The TMS target error: the PHM the method tracked with registered to the true head (a method
  // without a PHM reports the true head frame itself).
  auto target =
      targetFigures(phm ? (perturbed ? perturbedModel : &exact) : nullptr, exact, *est, truth);
  if (!target.ok()) {
    std::fprintf(stderr, "nasion bench accuracy: %s\n", target.error().message.c_str());
    return false;
  }
  record(id, key, track::toString(m), phm ? (perturbed ? "perturbed" : "exact") : "none", r, ra,
         &*target);
  std::fprintf(stderr,
               "  subject %d %-22s %.3f mm %.3f deg %.2f %%; aligned %.3f mm %.3f deg; target "
               "median %.3f p95 %.3f max %.3f mm\n",
               id, key.c_str(), r.overall.translationRmsdMm, r.overall.rotationRmsdDeg,
               r.overall.failureRatePct, ra.overall.translationRmsdMm, ra.overall.rotationRmsdDeg,
               target->report.all.medianMm, target->report.all.p95Mm, target->report.all.maxMm);
  return true;
}

bool AccuracyRun::subject(int id, landmarks::Detector& det, bool discardRecordings) {
  const auto fail = [](const core::Error& e) {
    std::fprintf(stderr, "nasion bench accuracy: %s\n", e.message.c_str());
    return false;
  };
  auto cached = protocolSession(m_dir, id, m_durationS, det);
  if (!cached.ok()) return fail(cached.error());
  const std::string session = cached.value();
  // The rig, the exact PHM and the truth (the recordings may have been discarded: --reuse).
  firmware::SessionOptions so;
  so.recordings = false;
  so.truth = firmware::Load::Required;
  auto opened = firmware::Session::open(session, so);
  if (!opened.ok()) return fail(opened.error());
  const phm::HeadModel& exact = *opened->phm;
  const std::vector<eval::Sample>& truth = *opened->truth;
  // Made again every run (cheap): what was removed is reported.
  phm::RigidPart rigid;
  phm::HeadModel pertModel =
      phm::perturbShape(exact, 1.5, static_cast<std::uint64_t>(id) + 7, &rigid);
  pertModel.provenance =
      R"({"source":"synthetic","perturbed_rms_mm":1.5,"rigid_part_removed":true})";
  if (auto s = phm::savePhm(pertModel, session + "/perturbed.phm"); !s.ok()) return fail(s.error());
  std::fprintf(stderr,
               "  subject %d perturbed PHM: 1.5 mm RMS shape error; rigid part removed %.3f mm "
               "%.3f deg\n",
               id, rigid.translationMm, rigid.rotationDeg);
  char rigidJson[160];
  std::snprintf(rigidJson, sizeof rigidJson,
                "%s{\"subject\":%d,\"rigid_part_removed_mm\":%.4f,\"rigid_part_removed_deg\":%.4f}",
                m_rigid.empty() ? "" : ",", id, rigid.translationMm, rigid.rotationDeg);
  m_rigid += rigidJson;
  {
    // The oracle: what the perturbed PHM's shape error alone costs a depth fit.
    const std::vector<eval::Sample> oracle = oraclePoses(exact, pertModel, opened->rig, truth);
    const eval::Report r = eval::compare(oracle, truth);
    const auto aligned = eval::compareAligned(oracle, truth, 100.0);
    if (!aligned.ok()) return fail(aligned.error());
    const eval::Report& ra = *aligned;
    const std::string key = "oracle-depth/perturbed";
    auto target = targetFigures(&pertModel, exact, oracle, truth);
    if (!target.ok()) return fail(target.error());
    std::fprintf(stderr,
                 "  subject %d %-22s %.3f mm %.3f deg; aligned %.3f mm %.3f deg; target median "
                 "%.3f p95 %.3f max %.3f mm\n",
                 id, key.c_str(), r.overall.translationRmsdMm, r.overall.rotationRmsdDeg,
                 ra.overall.translationRmsdMm, ra.overall.rotationRmsdDeg,
                 target->report.all.medianMm, target->report.all.p95Mm, target->report.all.maxMm);
    record(id, key, "oracle-depth", "perturbed", r, ra, &*target);
  }
  for (const track::Method m : track::kAllMethods) {
    if (m_fusedOnly && m != track::Method::Fused) continue;
    for (const bool pert : {false, true}) {
      if (pert && !usesPhm(m)) continue;
      const phm::HeadModel* model = pert ? &pertModel : nullptr;
      if (!method(id, session, m, exact, model, truth)) return false;
      if (m == track::Method::Fused && !m_calibratedRig.empty() &&
          !method(id, session, m, exact, model, truth, m_calibratedRig))
        return false;
    }
  }
  if (discardRecordings) {
    // Every method's poses are written: the recordings (5.4 GB per 61 s subject) are no longer
    // needed for --reuse, which reads subject.phm, truth.csv and the poses.
    std::error_code ec;
    for (const char* f : {"/master.mkv", "/subordinate.mkv"})
      std::filesystem::remove(session + f, ec);
  }
  return true;
}

void AccuracyRun::writeJson() const {
  std::string json = "{\"subjects\":" + std::to_string(m_subjects) +
                     ",\"duration_s\":" + std::to_string(m_durationS) + ",\"runs\":[" + m_runs +
                     "],\"perturbed_phm\":[" + m_rigid + "],\"per_dof_aligned_median\":[";
  bool first = true;
  for (const auto& [key, segs] : m_dof) {
    for (const auto& [seg, v] : segs) {
      char item[256];
      std::snprintf(item, sizeof item,
                    "%s{\"run\":\"%s\",\"segment\":\"%s\",\"translation_rmsd_mm\":%.4f,"
                    "\"rotation_rmsd_deg\":%.4f}",
                    first ? "" : ",", key.c_str(), seg.c_str(), medianOf(v[0]), medianOf(v[1]));
      json += item;
      first = false;
    }
  }
  json += "]}\n";
  std::ofstream(m_dir + "/bench-accuracy.json") << json;
  writeDofPlot(m_dof, m_dir + "/bench-accuracy-dof.svg");
}

void AccuracyRun::printTable() const {
  std::printf(
      "%d subjects x protocol (%.0f s each), 1080p; statistics over subjects (log space, "
      "back-transformed)\n",
      m_subjects, m_durationS);
  std::printf("%-24s %28s %28s %20s\n", "method / PHM", "translation RMSD mm", "rotation RMSD deg",
              "failure %");
  std::printf("%-24s %28s %28s %20s\n", "", "mean  median  [IQR]", "mean  median  [IQR]",
              "median [IQR]");
  for (const bool aligned : {false, true}) {
    std::printf(
        aligned ? "\nafter the study's spatial alignment (constant head-frame offset removed):\n"
                : "\ndirect, in the true head frame:\n");
    for (const auto& [key, a] : m_acc) {
      const Stats t = logStats(aligned ? a.ta : a.t), r = logStats(aligned ? a.ra : a.r),
                  f = plainStats(a.f);
      std::printf("%-24s %6.3f %6.3f [%5.3f-%5.3f] %6.3f %6.3f [%5.3f-%5.3f] %6.3f [%5.3f-%5.3f]\n",
                  key.c_str(), t.mean, t.median, t.q1, t.q3, r.mean, r.median, r.q1, r.q3, f.median,
                  f.q1, f.q3);
    }
  }
  std::printf(
      "\nTMS target error at the true C3, C4, F3, Fz, Cz and 20 mm beneath C3 (the model "
      "registered to the true head by landmarks, then its face); over subjects: median of the "
      "medians, median of the p95s, max of the maxima, mm (target: median <= 1.0, p95 <= 2.0 "
      "with an enrolled PHM)\n");
  for (const auto& [key, a] : m_acc) {
    if (a.targetMedian.empty()) continue;
    std::printf("%-24s median %6.3f  p95 %6.3f  max %7.3f\n", key.c_str(),
                plainStats(a.targetMedian).median, plainStats(a.targetP95).median,
                *std::max_element(a.targetMax.begin(), a.targetMax.end()));
  }
  std::printf("JSON: %s/bench-accuracy.json; per-DoF plot: %s/bench-accuracy-dof.svg\n",
              m_dir.c_str(), m_dir.c_str());
}

void AccuracyRun::printCalibratedRigChange() const {
  if (m_calibratedRig.empty()) return;
  std::printf(
      "\nthe fused rows tracked with the calibrated rig (%s) instead of the true one: change per "
      "subject, calibrated minus true (target: |change| <= 0.1 mm / 0.05 deg)\n",
      m_calibratedRig.c_str());
  for (const char* phmKind : {"exact", "perturbed"}) {
    const std::string base = std::string("fused/") + phmKind;
    const auto a = m_acc.find(base), b = m_acc.find(base + "/calibrated-rig");
    if (a == m_acc.end() || b == m_acc.end()) continue;
    double maxT = 0, maxR = 0, maxTarget = 0;
    for (std::size_t i = 0; i < std::min(a->second.t.size(), b->second.t.size()); ++i) {
      const double dt = b->second.t[i] - a->second.t[i], dr = b->second.r[i] - a->second.r[i];
      const double dg = b->second.targetMedian[i] - a->second.targetMedian[i];
      std::printf(
          "  %-16s subject %zu: translation RMSD %+.4f mm, rotation RMSD %+.4f deg, "
          "target median %+.4f mm, failures %+.3f %%\n",
          base.c_str(), i, dt, dr, dg, b->second.f[i] - a->second.f[i]);
      maxT = std::max(maxT, std::abs(dt));
      maxR = std::max(maxR, std::abs(dr));
      maxTarget = std::max(maxTarget, std::abs(dg));
    }
    std::printf("  %-16s largest |change|: %.4f mm, %.4f deg, target median %.4f mm\n",
                base.c_str(), maxT, maxR, maxTarget);
  }
}

// The rig calibrated from a synthetic calibration session of the benchmark's (default) rig,
// cached in DIR/calibration-default-rig: what `nasion calibrate` makes of it, and its error.
core::Expected<std::string> calibratedRig(const std::string& dir) {
  sim::CalibrationSessionOptions co;
  co.session.outDir = dir + "/calibration-default-rig";
  co.session.seed = 7;
  co.board = calib::parseBoardSpec(calib::kDefaultBoard).value();
  const std::string out = co.session.outDir + "/rig-calibrated.json";
  if (!std::filesystem::exists(out)) {
    std::fprintf(stderr, "nasion bench: generating %s\n", co.session.outDir.c_str());
    if (auto s = sim::writeCalibrationSession(co); !s.ok()) return s.error();
    auto c = firmware::calibrateSession(co.session.outDir, co.board);
    if (!c.ok()) return c.error();
    if (!c->ok()) return core::makeError("the benchmark's calibration: " + c->refusal);
    if (auto s = firmware::writeFileAtomically(out, core::serializeRig(c->rig)); !s.ok())
      return s.error();
  }
  auto cal = core::loadRig(out);
  if (!cal.ok()) return cal.error();
  auto truth = core::loadRig(co.session.outDir + "/rig.json");
  if (!truth.ok()) return truth.error();
  const core::Se3 d = cal->ref_T_sub * truth->ref_T_sub.inverse();
  std::fprintf(stderr,
               "  calibrated rig %s: ref_T_sub off the truth by %.4f mm, %.5f deg (baseline "
               "%.3f vs %.3f mm)\n",
               out.c_str(), (cal->ref_T_sub.translation() - truth->ref_T_sub.translation()).norm(),
               core::logSo3(d.rotation()).norm() * 180.0 / std::numbers::pi,
               cal->ref_T_sub.translation().norm(), truth->ref_T_sub.translation().norm());
  return out;
}

}  // namespace

int benchAccuracy(const AccuracyOptions& o) {
  auto det = landmarks::Detector::create();
  if (!det.ok()) {
    std::fprintf(stderr, "nasion bench accuracy: %s\n", det.error().message.c_str());
    return 1;
  }
  std::string rig;
  if (o.calibratedRig) {
    auto r = calibratedRig(o.dir);
    if (!r.ok()) {
      std::fprintf(stderr, "nasion bench accuracy: %s\n", r.error().message.c_str());
      return 1;
    }
    rig = r.value();
  }
  AccuracyRun run(o, rig);
  for (int id = o.from; id < o.subjects; ++id) {
    if (!run.subject(id, *det.value(), o.discardRecordings)) return 1;
  }
  run.writeJson();
  run.printTable();
  run.printCalibratedRigChange();
  return 0;
}

}  // namespace nasion::cli
