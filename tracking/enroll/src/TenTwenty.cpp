#include "nasion/tracking/enroll/TenTwenty.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>

namespace nasion::enroll {

namespace {

using core::Vec3;

// Surface points along an arc of rays from `c` in the plane spanned by e1 (angle 0) and e2
// (angle pi/2), from angle 0 to `end`; returns the points at the given fractions of arc length.
bool arcPoints(const Surface& s, const Vec3& c, const Vec3& e1, const Vec3& e2, double end,
               std::initializer_list<double> fractions, std::vector<Vec3>& out) {
  constexpr int kSteps = 240;
  std::vector<Vec3> pts;
  std::vector<double> len;
  for (int k = 0; k <= kSteps; ++k) {
    const double a = end * k / kSteps;
    Vec3 hit;
    if (!s.raycast(c, std::cos(a) * e1 + std::sin(a) * e2, hit)) continue;
    len.push_back(pts.empty() ? 0.0 : len.back() + (hit - pts.back()).norm());
    pts.push_back(hit);
  }
  if (pts.size() < kSteps / 2) return false;
  out.clear();
  for (double f : fractions) {
    const double target = f * len.back();
    const auto it = std::lower_bound(len.begin(), len.end(), target);
    const std::size_t i =
        std::min<std::size_t>(static_cast<std::size_t>(it - len.begin()), pts.size() - 1);
    if (i == 0) {
      out.push_back(pts[0]);
      continue;
    }
    const double t = (target - len[i - 1]) / std::max(1e-9, len[i] - len[i - 1]);
    out.push_back(pts[i - 1] + (pts[i] - pts[i - 1]) * t);
  }
  return true;
}

double angleInPlane(const Vec3& v, const Vec3& e1, const Vec3& e2) {
  double a = std::atan2(v.dot(e2), v.dot(e1));
  if (a < 0) a += 2 * std::numbers::pi;
  return a;
}

Vec3 orthogonalTo(const Vec3& v, const Vec3& unit) {
  return (v - unit * unit.dot(v)).normalized();
}

}  // namespace

Vec3 tenTwentyCentre(const Fiducials& f) noexcept {
  const Vec3 x = (f.rpa - f.lpa).normalized();
  const Vec3 mid = 0.5 * (f.lpa + f.rpa);
  return mid - x * x.dot(mid - f.nasion);
}

core::Expected<std::vector<phm::NamedPoint>> placeTenTwenty(const Surface& s, const Fiducials& f) {
  const Vec3 c = tenTwentyCentre(f);
  const Vec3 x = (f.rpa - f.lpa).normalized();
  const Vec3 up = x.cross(f.nasion - c).normalized();
  std::vector<Vec3> mid, cor, circ;
  {
    const Vec3 e1 = (f.nasion - c).normalized();
    const Vec3 e2 = orthogonalTo(up, e1);
    const double end = angleInPlane(f.inion - c, e1, e2);
    if (!arcPoints(s, c, e1, e2, end, {0.1, 0.3, 0.5, 0.7, 0.9}, mid))
      return core::makeError("10-20: the midline arc (nasion to inion) could not be traced");
  }
  const Vec3 cz = mid[2];
  {
    const Vec3 e1 = (f.lpa - c).normalized();
    const Vec3 e2 = orthogonalTo(cz - c, e1);
    const double end = angleInPlane(f.rpa - c, e1, e2);
    if (!arcPoints(s, c, e1, e2, end, {0.1, 0.3, 0.5, 0.7, 0.9}, cor))
      return core::makeError("10-20: the coronal arc (lpa to rpa) could not be traced");
  }
  {
    // The circumference passes through Fpz, T7, Oz and T8: its plane is parallel to T7-T8 and
    // Fpz-Oz through the mean of the four, and its rays start from c moved into that plane.
    const Vec3 normal = (cor[4] - cor[0]).cross(mid[0] - mid[4]).normalized();
    const Vec3 at = 0.25 * (mid[0] + mid[4] + cor[0] + cor[4]);
    const Vec3 cc = c - normal * normal.dot(c - at);
    const Vec3 e1 = (mid[0] - cc).normalized();
    const Vec3 e2 = orthogonalTo(cor[0] - cc, e1);
    if (!arcPoints(s, cc, e1, e2, 2 * std::numbers::pi,
                   {0.05, 0.15, 0.35, 0.45, 0.55, 0.65, 0.85, 0.95}, circ))
      return core::makeError(
          "10-20: the circumference (through Fpz, T7, Oz, T8) could not be traced");
  }
  std::vector<phm::NamedPoint> points = {
      {"Fpz", mid[0]}, {"Fz", mid[1]},  {"Cz", mid[2]},  {"Pz", mid[3]},  {"Oz", mid[4]},
      {"T7", cor[0]},  {"C3", cor[1]},  {"C4", cor[3]},  {"T8", cor[4]},  {"Fp1", circ[0]},
      {"F7", circ[1]}, {"P7", circ[2]}, {"O1", circ[3]}, {"O2", circ[4]}, {"P8", circ[5]},
      {"F8", circ[6]}, {"Fp2", circ[7]}};
  const auto between = [&](const char* name, std::initializer_list<const char*> around) -> bool {
    Vec3 dir = Vec3::Zero();
    for (const char* a : around) {
      for (const auto& p : points) {
        if (p.name == a) dir += (p.pMm - c).normalized();
      }
    }
    Vec3 hit;
    if (!s.raycast(c, dir, hit)) return false;
    points.push_back({name, hit});
    return true;
  };
  if (!between("F3", {"Fz", "F7", "Fp1", "C3"}) || !between("F4", {"Fz", "F8", "Fp2", "C4"}) ||
      !between("P3", {"Pz", "P7", "O1", "C3"}) || !between("P4", {"Pz", "P8", "O2", "C4"}))
    return core::makeError("10-20: an intermediate position (F3, F4, P3, P4) could not be placed");
  return points;
}

}  // namespace nasion::enroll
