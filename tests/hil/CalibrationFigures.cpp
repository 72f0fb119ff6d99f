// calibration_figures: the rig calibration's error against the truth over several rigs and seeds
// (synthetic calibration sessions -> firmware::calibrateSession). Not a ctest: each session takes
// tens of seconds.
//   build/ci/tests/hil/calibration_figures [RIGS [SEEDS [COLOR [BOARD [DURATION_S [EVERY]]]]]]
//   e.g. calibration_figures 3 2 1080p charuco:8x6:40:30 12 5
// Rig 0 is the default rig; rig k > 0 is drawn from k: baseline 250..450 mm, y and z offsets
// within 10 mm, each rotation component within 3 deg.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>

#include "nasion/firmware/session/Calibrate.hpp"
#include "nasion/sim/session/CalibrationSession.hpp"
#include "nasion/tracking/core/Random.hpp"

int main(int argc, char** argv) {
  using namespace nasion;
  constexpr double kDeg = std::numbers::pi / 180.0;
  const int rigs = argc > 1 ? std::atoi(argv[1]) : 3;
  const int seeds = argc > 2 ? std::atoi(argv[2]) : 2;
  const std::string color = argc > 3 ? argv[3] : "1080p";
  const std::string board = argc > 4 ? argv[4] : calib::kDefaultBoard;
  const double duration = argc > 5 ? std::atof(argv[5]) : 12.0;
  const int every = argc > 6 ? std::atoi(argv[6]) : 5;
  double worstT = 0, worstR = 0, worstRms = 0;
  int failures = 0;
  for (int k = 0; k < rigs; ++k) {
    for (int s = 1; s <= seeds; ++s) {
      sim::CalibrationSessionOptions co;
      co.session.outDir = "/tmp/calib-figures-" + std::to_string(k) + "-" + std::to_string(s);
      co.session.color = color == "720p"    ? core::ColorResolution::R720p
                         : color == "2160p" ? core::ColorResolution::R2160p
                                            : core::ColorResolution::R1080p;
      co.session.durationS = duration;
      co.session.seed = static_cast<std::uint64_t>(s);
      auto spec = calib::parseBoardSpec(board);
      if (!spec.ok()) {
        std::fprintf(stderr, "%s\n", spec.error().message.c_str());
        return 2;
      }
      co.board = spec.value();
      if (k > 0) {
        core::SplitMix64 r{static_cast<std::uint64_t>(k) * 1000003};
        co.session.ref_T_sub = core::Se3(
            core::expSo3(core::Vec3(r.symmetric(), r.symmetric(), r.symmetric()) * 3 * kDeg),
            core::Vec3(250 + 200 * r.uniform(), 10 * r.symmetric(), 10 * r.symmetric()));
      }
      const auto truth = sim::makeRig(co.session.ref_T_sub).value().calibration.ref_T_sub;
      if (auto st = sim::writeCalibrationSession(co); !st.ok()) {
        std::fprintf(stderr, "%s\n", st.error().message.c_str());
        return 1;
      }
      firmware::CalibrateSessionOptions o;
      o.every = every;
      auto c = firmware::calibrateSession(co.session.outDir, co.board, o);
      if (!c.ok() || !c->ok()) {
        std::printf("rig %d seed %d: refused: %s\n", k, s,
                    c.ok() ? c->refusal.c_str() : c.error().message.c_str());
        ++failures;
        continue;
      }
      const calib::RigCalibResult& r = c->result;
      const double dt = (r.ref_T_sub.translation() - truth.translation()).norm();
      const double dr =
          core::logSo3(r.ref_T_sub.rotation() * truth.rotation().conjugate()).norm() / kDeg;
      worstT = std::max(worstT, dt);
      worstR = std::max(worstR, dr);
      worstRms = std::max(worstRms, r.rmsPx);
      std::printf(
          "rig %d seed %d (baseline %.1f mm): %d/%d views, RMS %.3f px, error %.3f mm %.4f deg, "
          "sigma %.3f %.3f %.3f mm %.4f %.4f %.4f deg\n",
          k, s, truth.translation().norm(), r.viewsUsed, c->examined, r.rmsPx, dt, dr, r.sigma[0],
          r.sigma[1], r.sigma[2], r.sigma[3] / kDeg, r.sigma[4] / kDeg, r.sigma[5] / kDeg);
      std::fflush(stdout);
    }
  }
  std::printf(
      "worst: %.3f mm, %.4f deg, RMS %.3f px; %d refused (targets 0.3 mm, 0.03 deg, 0.3 px)\n",
      worstT, worstR, worstRms, failures);
  return failures == 0 && worstT <= 0.3 && worstR <= 0.03 && worstRms <= 0.3 ? 0 : 1;
}
