#include "nasion/sim/scene/Rig.hpp"

#include <numbers>

namespace nasion::sim {

extern const char* const kMasterCalibrationJson;
extern const char* const kSubordinateCalibrationJson;

core::Expected<Rig> makeRig(const std::optional<core::Se3>& ref_T_sub) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  Rig r;
  const char* json[2] = {kMasterCalibrationJson, kSubordinateCalibrationJson};
  for (int d = 0; d < 2; ++d) {
    auto cal = core::parseK4aCalibration(
        json[d], d == 0 ? "synthetic master calibration" : "synthetic subordinate calibration");
    if (!cal.ok()) return cal.error();
    r.device[d] = cal.value();
    r.calibrationJson[d] = json[d];
    r.serial[d] = cal->serial;
  }
  // Coplanar, 355 mm apart horizontally; a mounting misalignment of a few tenths of a degree, as a
  // stereo calibration of a real bracket finds.
  const core::Quat q = Eigen::AngleAxisd(0.30 * kDeg, core::Vec3::UnitY()) *
                       Eigen::AngleAxisd(-0.20 * kDeg, core::Vec3::UnitX()) *
                       Eigen::AngleAxisd(0.15 * kDeg, core::Vec3::UnitZ()) * core::Quat::Identity();
  r.calibration.ref_T_sub = ref_T_sub.value_or(core::Se3(q, core::Vec3(355.0, 0.6, -0.8)));
  r.calibration.master = {r.serial[0], r.device[0].color_T_depth()};
  r.calibration.subordinate = {r.serial[1], r.device[1].color_T_depth()};
  return r;
}

}  // namespace nasion::sim
