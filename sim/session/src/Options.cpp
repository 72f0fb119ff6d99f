#include <cmath>
#include <string>

#include "nasion/sim/session/Session.hpp"

namespace nasion::sim {

core::Status validate(const SessionOptions& o) {
  const auto bad = [](const std::string& opt, const std::string& why) {
    return core::Status(core::makeError(opt + ": " + why));
  };
  if (o.outDir.empty()) return bad("--out", "required");
  if (o.subject < 0 || o.subject > 9999) return bad("--subject", "expected 0..9999");
  if (!(o.distanceMm >= 500 && o.distanceMm <= 900))
    return bad("--distance-mm", "expected 500..900 mm");
  if (!(o.durationS >= 0 && o.durationS <= 3600))
    return bad("--duration-s", "expected 0..3600 s (0: the preset's length)");
  if (!(o.wallMm >= o.distanceMm + 300 && o.wallMm <= 5000))
    return bad("--wall-mm", "expected distance + 300 .. 5000 mm");
  if (o.color != core::ColorResolution::R720p && o.color != core::ColorResolution::R1080p &&
      o.color != core::ColorResolution::R2160p)
    return bad("--color", "expected 720p, 1080p or 2160p");
  const SensorOptions& s = o.sensor;
  if (!(s.depthNoiseAMm >= 0 && s.depthNoiseAMm <= 50))
    return bad("--depth-noise-a-mm", "expected 0..50");
  if (!(s.depthNoiseBMm >= 0 && s.depthNoiseBMm <= 50))
    return bad("--depth-noise-b-mm", "expected 0..50");
  if (!(std::abs(s.depthSkinBiasMm) <= 50)) return bad("--depth-skin-bias-mm", "expected -50..50");
  if (!(s.depthMaxIncidenceDeg > 0 && s.depthMaxIncidenceDeg <= 90))
    return bad("--depth-max-incidence-deg", "expected (0, 90]");
  if (!(s.flyingJumpMm > 0)) return bad("--flying-jump-mm", "expected > 0");
  if (!(s.flyingProbability >= 0 && s.flyingProbability <= 1))
    return bad("--flying-probability", "expected 0..1");
  if (!(s.depthMinMm >= 0 && s.depthMinMm < s.depthMaxMm && s.depthMaxMm <= 65535))
    return bad("--depth-min-mm/--depth-max-mm", "expected 0 <= min < max <= 65535");
  if (!(s.colorReadNoise >= 0 && s.colorReadNoise <= 50))
    return bad("--color-read-noise", "expected 0..50 DN");
  if (!(s.colorShotNoise >= 0 && s.colorShotNoise <= 5))
    return bad("--color-shot-noise", "expected 0..5");
  if (!(s.exposure > 0 && s.exposure <= 4)) return bad("--exposure", "expected (0, 4]");
  if (s.jpegQuality < 1 || s.jpegQuality > 100) return bad("--jpeg-quality", "expected 1..100");
  if (!(s.motionBlurMs >= 0 && s.motionBlurMs <= 33))
    return bad("--motion-blur-ms", "expected 0..33 ms");
  for (const Occlusion& oc : o.occlusions) {
    if (!(oc.startS >= 0 && oc.durationS > 0))
      return bad("--occlusion", "expected START_S:DURATION_S with START >= 0, DURATION > 0");
  }
  for (const DropWindow& d : o.drops) {
    if (d.device < 0 || d.device > 1 || !(d.startS >= 0 && d.durationS > 0))
      return bad("--drop", "expected master|subordinate:START_S:DURATION_S");
  }
  if (!(o.randomDropProbability >= 0 && o.randomDropProbability < 1))
    return bad("--random-drops", "expected 0..1");
  for (double t : o.triggerTimesS) {
    if (!(t >= 0)) return bad("--triggers", "times must be >= 0 s");
  }
  if (!(o.referenceRateHz > 0 && o.referenceRateHz <= 1000))
    return bad("--reference-rate-hz", "expected (0, 1000]");
  if (!(o.referenceNoiseMm >= 0) || !(o.referenceNoiseDeg >= 0))
    return bad("--reference-noise", "expected >= 0");
  if (!(o.referenceDropProbability >= 0 && o.referenceDropProbability < 1))
    return bad("--reference-drops", "expected 0..1");
  if (o.ref_T_sub) {
    const double baseline = o.ref_T_sub->translation().norm();
    const double angleDeg = core::logSo3(o.ref_T_sub->rotation()).norm() * 180.0 / 3.14159265358979;
    if (!(baseline >= 50 && baseline <= 2000) || !(angleDeg <= 60))
      return bad("--subordinate-pose",
                 "expected a baseline of 50..2000 mm and a rotation of at most 60 deg");
  }
  if (o.rigBump) {
    const double shift = o.rigBump->sub_T_bumped.translation().norm();
    const double angleDeg =
        core::logSo3(o.rigBump->sub_T_bumped.rotation()).norm() * 180.0 / 3.14159265358979;
    if (!(o.rigBump->atS >= 0) || !(shift <= 100) || !(angleDeg <= 20))
      return bad("--rig-bump",
                 "expected a time >= 0 s, a shift of at most 100 mm and a rotation "
                 "of at most 20 deg");
  }
  return core::Ok{};
}

}  // namespace nasion::sim
