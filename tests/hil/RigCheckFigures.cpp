// rig_check_figures: the rig check's false alarms and detection delay over subjects and seeds:
// a session per subject and seed (720p, random motion) whose subordinate turns by 0.5 deg at half
// its duration, tracked with the exact PHM and with one 1.5 mm RMS off the head, the check on its
// defaults (the change since its first full window). Not a ctest: each session takes tens of
// seconds.
//   build/ci/tests/hil/rig_check_figures [SUBJECTS [SEEDS [DURATION_S [BUMP_DEG [STATISTIC
//   [REF]]]]]]
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>

#include "RigCheckRun.hpp"
#include "nasion/sim/session/Session.hpp"
#include "nasion/sim/subject/Subject.hpp"
#include "nasion/tracking/phm/Perturb.hpp"

int main(int argc, char** argv) {
  using namespace nasion;
  constexpr double kDeg = std::numbers::pi / 180.0;
  const int subjects = argc > 1 ? std::atoi(argv[1]) : 3;
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 2;
  const double duration = argc > 3 ? std::atof(argv[3]) : 16.0;
  const double bumpDeg = argc > 4 ? std::atof(argv[4]) : 0.5;
  // STATISTIC: depth (the depth cameras' agreement) or fits (single-camera fits); REFERENCE:
  // start or absolute.
  track::RigCheckConfig check;
  if (argc > 5)
    check.statistic = std::string(argv[5]) == "fits" ? track::RigStatistic::CameraFits
                                                     : track::RigStatistic::DepthAgreement;
  if (argc > 6) check.sinceStart = std::string(argv[6]) == "start";
  auto det = landmarks::Detector::create();
  if (!det.ok()) {
    std::fprintf(stderr, "rig_check_figures: %s\n", det.error().message.c_str());
    return 1;
  }
  // RIG_SESSION=DIR: that session (no bump) with its own PHM, the false alarms alone.
  if (const char* dir = std::getenv("RIG_SESSION")) {
    const test::RigCheckFigures f = test::trackRigCheck(dir, nullptr, check, 1e9, **det);
    if (!f.ok) {
      std::fprintf(stderr, "rig_check_figures: %s\n", f.error.c_str());
      return 1;
    }
    std::printf("%s: %d frames, %d valid, %d flagged, the largest change %.3f mm %.4f deg\n", dir,
                f.framesBefore, f.validBefore, f.flaggedBefore, f.maxBeforeMm, f.maxBeforeDeg);
    return 0;
  }
  int falseAlarmRuns = 0, missed = 0, runs = 0;
  double worstDelay = 0;
  std::printf(
      "subject seed phm        frames_before flagged_before max_change_mm max_change_deg "
      "flagged_after_s end_mm end_deg\n");
  for (int id = 0; id < subjects; ++id) {
    auto subject = sim::makeSubject(sim::defaultAssets(), id, **det);
    if (!subject.ok()) {
      std::fprintf(stderr, "rig_check_figures: %s\n", subject.error().message.c_str());
      return 1;
    }
    const phm::HeadModel perturbed =
        phm::perturbShape(subject->model, 1.5, static_cast<std::uint64_t>(id) + 7);
    for (int seed = 1; seed <= seeds; ++seed) {
      sim::SessionOptions so;
      so.outDir = "/tmp/rig-check-figures-" + std::to_string(id) + "-" + std::to_string(seed);
      const bool rendered = std::getenv("RIG_FIGURES_REUSE") != nullptr;
      so.color = core::ColorResolution::R720p;
      so.preset = sim::Preset::Random;
      so.durationS = duration;
      so.seed = static_cast<std::uint64_t>(seed);
      const double bumpS = duration / 2;
      so.rigBump = sim::SessionOptions::RigBump{
          bumpS, core::Se3(core::expSo3(core::Vec3(0, bumpDeg * kDeg, 0)), core::Vec3::Zero())};
      if (auto w = rendered ? core::Status{core::Ok{}} : sim::writeSession(so, *subject); !w.ok()) {
        std::fprintf(stderr, "rig_check_figures: %s\n", w.error().message.c_str());
        return 1;
      }
      for (const bool exact : {true, false}) {
        const test::RigCheckFigures f =
            test::trackRigCheck(so.outDir, exact ? nullptr : &perturbed, check, bumpS, **det);
        if (!f.ok) {
          std::fprintf(stderr, "rig_check_figures: %s\n", f.error.c_str());
          return 1;
        }
        ++runs;
        falseAlarmRuns += f.flaggedBefore > 0 ? 1 : 0;
        missed += f.firstFlagS < 0 ? 1 : 0;
        worstDelay = std::max(worstDelay, f.firstFlagS);
        std::printf("%7d %4d %-10s %13d %14d %13.3f %14.4f %15.2f %6.3f %7.4f\n", id, seed,
                    exact ? "exact" : "1.5mm-off", f.framesBefore, f.flaggedBefore, f.maxBeforeMm,
                    f.maxBeforeDeg, f.firstFlagS, f.lastMm, f.lastDeg);
        std::fflush(stdout);
      }
    }
  }
  std::printf(
      "rig_check_figures: %d runs, %d with a false alarm before the bump, %d bumps missed, "
      "the slowest flagged %.2f s after its bump\n",
      runs, falseAlarmRuns, missed, worstDelay);
  return 0;
}
