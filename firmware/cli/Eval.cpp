// nasion eval POSES.csv REFERENCE.csv [--align] [--json] [--plot OUT.svg]
//             [--model M.phm --true-model T.phm]: the study's metrics and the TMS target error.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <utility>

#include "Commands.hpp"
#include "TargetFigures.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion::cli {

namespace {
void writeSvg(const eval::Report& r, const std::string& path) {
  std::ofstream f(path);
  const double W = 900, H = 420;
  f << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
    << "' font-family='sans-serif' font-size='12'>\n";
  f << "<rect width='100%' height='100%' fill='white'/>\n";
  if (r.errorTimesUs.empty()) {
    f << "<text x='20' y='20'>no matched frames</text></svg>\n";
    return;
  }
  const double t0 = static_cast<double>(r.errorTimesUs.front()),
               t1 = static_cast<double>(r.errorTimesUs.back());
  double maxT = 1e-9, maxR = 1e-9;
  for (double v : r.translationErrorMm) maxT = std::max(maxT, v);
  for (double v : r.rotationErrorDeg) maxR = std::max(maxR, v);
  const auto plot = [&](const std::vector<double>& v, double maxV, double y0, const char* color,
                        const char* label) {
    f << "<text x='10' y='" << y0 - 165 << "'>" << label << " (max " << maxV
      << ")</text>\n<polyline fill='none' stroke='" << color << "' points='";
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double x =
          50 + (W - 70) * (static_cast<double>(r.errorTimesUs[i]) - t0) / std::max(1.0, t1 - t0);
      f << x << "," << y0 - 150 * v[i] / maxV << " ";
    }
    f << "'/>\n<line x1='50' y1='" << y0 << "' x2='" << W - 20 << "' y2='" << y0
      << "' stroke='black'/>\n";
  };
  plot(r.translationErrorMm, maxT, 195, "steelblue", "translation error, mm");
  plot(r.rotationErrorDeg, maxR, 395, "firebrick", "rotation error, deg");
  f << "</svg>\n";
}

struct EvalArgs {
  std::string poses, reference, plot, model, trueModel;
  bool json = false, align = false;
  double maxOffsetMs = 3000;
  CLI::Option* maxOffset = nullptr;
};

int runEval(const EvalArgs& a) {
  const std::string& poses = a.poses;
  const std::string& reference = a.reference;
  const std::string& plot = a.plot;
  const bool json = a.json;
  // --max-offset-ms implies --align.
  const bool align = a.align || a.maxOffset->count() > 0;
  const double maxOffsetMs = a.maxOffsetMs;
  auto est = eval::loadSamples(poses);
  if (!est.ok()) {
    std::fprintf(stderr, "nasion eval: %s\n", est.error().message.c_str());
    return 1;
  }
  auto ref = eval::loadSamples(reference);
  if (!ref.ok()) {
    std::fprintf(stderr, "nasion eval: %s\n", ref.error().message.c_str());
    return 1;
  }
  eval::Report r = eval::compare(*est, *ref);
  if (align || r.overall.frames * 2 < est->size()) {
    auto aligned = eval::compareAligned(*est, *ref, maxOffsetMs);
    if (!aligned.ok()) {
      std::fprintf(stderr, "nasion eval: %s against %s: %s\n", poses.c_str(), reference.c_str(),
                   aligned.error().message.c_str());
      return 1;
    }
    r = std::move(*aligned);
  }
  if (!plot.empty()) writeSvg(r, plot);
  // The target error, when the true head is known: against the reference as it is (a truth on
  // the same clock and frame), never after the alignment, which would absorb the model's error.
  std::string target;
  if (!a.trueModel.empty()) {
    auto truthModel = phm::loadPhm(a.trueModel);
    if (!truthModel.ok()) {
      std::fprintf(stderr, "nasion eval: %s\n", truthModel.error().message.c_str());
      return 1;
    }
    core::Expected<phm::HeadModel> model = phm::HeadModel{};
    if (!a.model.empty()) model = phm::loadPhm(a.model);
    if (!model.ok()) {
      std::fprintf(stderr, "nasion eval: %s\n", model.error().message.c_str());
      return 1;
    }
    auto f = targetFigures(a.model.empty() ? nullptr : &*model, *truthModel, *est, *ref);
    if (!f.ok()) {
      std::fprintf(stderr, "nasion eval: %s\n", f.error().message.c_str());
      return 1;
    }
    target = json ? targetJson(*f) : targetLine(*f);
  }
  const auto& o = r.overall;
  if (json) {
    std::printf(
        "{\"frames\":%zu,\"valid\":%zu,\"translation_rmsd_mm\":%.4f,\"rotation_rmsd_deg\":%.4f,"
        "\"failure_rate_pct\":%.4f,\"aligned\":%s,\"time_offset_ms\":%.3f,\"per_dof\":[",
        o.frames, o.valid, o.translationRmsdMm, o.rotationRmsdDeg, o.failureRatePct,
        r.alignment.applied ? "true" : "false", r.alignment.timeOffsetMs);
    for (std::size_t i = 0; i < r.perDof.size(); ++i) {
      const auto& d = r.perDof[i];
      std::printf(
          "%s{\"segment\":\"%s\",\"frames\":%zu,\"translation_rmsd_mm\":%.4f,\"rotation_rmsd_deg\":"
          "%.4f,"
          "\"failure_rate_pct\":%.4f}",
          i ? "," : "", d.segment.c_str(), d.errors.frames, d.errors.translationRmsdMm,
          d.errors.rotationRmsdDeg, d.errors.failureRatePct);
    }
    std::printf("]%s%s}\n", target.empty() ? "" : ",\"target_error\":", target.c_str());
  } else {
    std::printf(
        "frames %zu, valid %zu: translation RMSD %.3f mm, rotation RMSD %.3f deg, failure rate "
        "%.3f %%\n",
        o.frames, o.valid, o.translationRmsdMm, o.rotationRmsdDeg, o.failureRatePct);
    if (r.alignment.applied)
      std::printf("aligned: time offset %.1f ms\n", r.alignment.timeOffsetMs);
    for (const auto& d : r.perDof)
      std::printf("  %-10s frames %5zu  translation %.3f mm  rotation %.3f deg  failures %.3f %%\n",
                  d.segment.c_str(), d.errors.frames, d.errors.translationRmsdMm,
                  d.errors.rotationRmsdDeg, d.errors.failureRatePct);
    if (!target.empty()) std::printf("%s\n", target.c_str());
  }
  return 0;
}

}  // namespace

Run addEval(CLI::App& cmd) {
  auto a = std::make_shared<EvalArgs>();
  cmd.footer(
      "Translation RMSD (mm), rotation RMSD (deg), failure rate (% of frames without a valid\n"
      "pose) and a per-DoF breakdown (the reference's segment column). Poses are matched to\n"
      "the reference by device time; with --align (automatic when fewer than half match) the\n"
      "reference is first aligned in time (cross-correlation) and space (trajectory fit), as\n"
      "the study did. JSON keys: firmware/cli/README.md.");
  cmd.add_option("POSES", a->poses, "the poses, Pose CSV")->required()->type_name("POSES.csv");
  cmd.add_option("REFERENCE", a->reference, "the reference (ground truth or a marker tracker)")
      ->required()
      ->type_name("REFERENCE.csv");
  cmd.add_flag("--align", a->align, "align the reference in time and space first");
  a->maxOffset = cmd.add_option("--max-offset-ms", a->maxOffsetMs,
                                "the time offset the alignment searches, ms (implies --align); on "
                                "a periodic motion a wide window can lock onto a wrong period")
                     ->type_name("MS")
                     ->check(within(0, 60000));
  cmd.add_option("--true-model", a->trueModel,
                 "the true head (a synthetic session's subject.phm): report the TMS target error "
                 "at its C3, C4, F3, Fz, Cz and 20 mm beneath C3")
      ->type_name("TRUE.phm");
  cmd.add_option("--model", a->model,
                 "the PHM the poses were tracked with, registered to --true-model by landmarks "
                 "and then its face (without it the poses are taken as the true head's)")
      ->type_name("MODEL.phm");
  cmd.add_flag("--json", a->json, "one JSON document instead of text");
  cmd.add_option("--plot", a->plot, "an SVG of the errors over time")->type_name("OUT.svg");
  return [a] { return runEval(*a); };
}

}  // namespace nasion::cli
