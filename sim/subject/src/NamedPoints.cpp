#include "NamedPoints.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>

namespace nasion::sim {

namespace {

using phm::NamedPoint;
using V3 = Eigen::Vector3f;
using V3d = Eigen::Vector3d;

struct Caster {
  const std::vector<V3>& p;
  const std::vector<Triangle>& t;
  // Nearest hit from `origin` along `dir`.
  bool cast(const V3d& origin, const V3d& dir, V3d& hit) const {
    double th = 0;
    if (!raycast(p, t, origin, dir.normalized(), th)) return false;
    hit = origin + dir.normalized() * th;
    return true;
  }
};

// Surface points along an arc of rays from `c` in the plane spanned by e1 (angle 0) and e2
// (angle pi/2), from angle 0 to `end`; returns the points at the given fractions of arc length.
bool arcPoints(const Caster& caster, const V3d& c, const V3d& e1, const V3d& e2, double end,
               const std::vector<double>& fractions, std::vector<V3d>& out) {
  constexpr int kSteps = 240;
  std::vector<V3d> pts;
  std::vector<double> len;
  for (int k = 0; k <= kSteps; ++k) {
    const double a = end * k / kSteps;
    V3d hit;
    if (!caster.cast(c, std::cos(a) * e1 + std::sin(a) * e2, hit)) continue;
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
    const double s = (target - len[i - 1]) / std::max(1e-9, len[i] - len[i - 1]);
    out.push_back(pts[i - 1] + (pts[i] - pts[i - 1]) * s);
  }
  return true;
}

double angleInPlane(const V3d& v, const V3d& e1, const V3d& e2) {
  double a = std::atan2(v.dot(e2), v.dot(e1));
  if (a < 0) a += 2 * std::numbers::pi;
  return a;
}

// The surface points along the arcs of the 10-20 system, from the centre c between the
// preauricular points: the midline (nasion to inion), the coronal arc (lpa to rpa through Cz) and
// the circumference (through Fpz and T7).
struct Arcs {
  std::vector<V3d> mid, cor, circ;
};
core::Expected<Arcs> traceArcs(const Caster& caster, const V3d& c, const V3d& nas, const V3d& lpa,
                               const V3d& rpa, const V3d& inion) {
  Arcs arcs;
  {
    const V3d e1 = (nas - c).normalized();
    const V3d e2 = (V3d(0, 0, 1) - e1 * e1.z()).normalized();
    const double end = angleInPlane(inion - c, e1, e2);
    if (!arcPoints(caster, c, e1, e2, end, {0.1, 0.3, 0.5, 0.7, 0.9}, arcs.mid))
      return core::makeError("head scan: the midline arc could not be traced");
  }
  const V3d cz = arcs.mid[2];
  {
    const V3d e1 = (lpa - c).normalized();
    V3d e2 = (cz - c) - e1 * e1.dot(cz - c);
    e2.normalize();
    const double end = angleInPlane(rpa - c, e1, e2);
    if (!arcPoints(caster, c, e1, e2, end, {0.1, 0.3, 0.5, 0.7, 0.9}, arcs.cor))
      return core::makeError("head scan: the coronal arc could not be traced");
  }
  {
    const V3d fpz = arcs.mid[0], t7 = arcs.cor[0];
    const V3d e1 = (fpz - c).normalized();
    V3d e2 = (t7 - c) - e1 * e1.dot(t7 - c);
    e2.normalize();
    if (!arcPoints(caster, c, e1, e2, 2 * std::numbers::pi,
                   {0.05, 0.15, 0.35, 0.45, 0.55, 0.65, 0.85, 0.95}, arcs.circ))
      return core::makeError("head scan: the circumference could not be traced");
  }
  return arcs;
}

// 10-20 positions (Jasper 1958; Oostenveld & Praamstra 2001 for the T7/T8/P7/P8 names): arcs of
// the scalp from the centre between the preauricular points.
core::Status addTenTwenty(const Caster& caster, const V3d& nas, const V3d& lpa, const V3d& rpa,
                          const V3d& inion, std::vector<NamedPoint>& points) {
  V3d c = 0.5 * (lpa + rpa);
  c.x() = 0;
  auto arcs = traceArcs(caster, c, nas, lpa, rpa, inion);
  if (!arcs.ok()) return arcs.error();
  const std::vector<V3d>&mid = arcs->mid, &cor = arcs->cor, &circ = arcs->circ;
  const auto add = [&](const char* name, const V3d& p) { points.push_back({name, p}); };
  add("Fpz", mid[0]);
  add("Fz", mid[1]);
  add("Cz", mid[2]);
  add("Pz", mid[3]);
  add("Oz", mid[4]);
  add("T7", cor[0]);
  add("C3", cor[1]);
  add("C4", cor[3]);
  add("T8", cor[4]);
  add("Fp1", circ[0]);
  add("F7", circ[1]);
  add("P7", circ[2]);
  add("O1", circ[3]);
  add("O2", circ[4]);
  add("P8", circ[5]);
  add("F8", circ[6]);
  add("Fp2", circ[7]);
  const auto between = [&](const char* name, std::initializer_list<const char*> around) -> bool {
    V3d dir = V3d::Zero();
    for (const char* a : around) {
      for (const auto& p : points) {
        if (p.name == a) dir += (p.pMm - c).normalized();
      }
    }
    V3d hit;
    if (!caster.cast(c, dir, hit)) return false;
    points.push_back({name, hit});
    return true;
  };
  if (!between("F3", {"Fz", "F7", "Fp1", "C3"}) || !between("F4", {"Fz", "F8", "Fp2", "C4"}) ||
      !between("P3", {"Pz", "P7", "O1", "C3"}) || !between("P4", {"Pz", "P8", "O2", "C4"}))
    return core::makeError("head scan: an intermediate 10-20 position could not be placed");
  return core::Ok{};
}

}  // namespace

core::Expected<std::vector<NamedPoint>> placeNamedPoints(const std::vector<V3>& positions,
                                                         const std::vector<Triangle>& triangles,
                                                         const V3d& nasion, double earZ) {
  const Caster caster{positions, triangles};
  std::vector<NamedPoint> points;
  points.push_back({"nasion", nasion});
  // Preauricular points and inion at the Frankfort-plane height: rays from outside towards the
  // midline in front of the tragus, and from behind along the midline.
  V3d lpa, rpa, inion;
  if (!caster.cast({-250.0, -78.0, earZ}, {1, 0, 0}, lpa) ||
      !caster.cast({250.0, -78.0, earZ}, {-1, 0, 0}, rpa) ||
      !caster.cast({0.0, -400.0, earZ + 5.0}, {0, 1, 0}, inion))
    return core::makeError("head scan: the preauricular points or the inion could not be placed");
  points.push_back({"inion", inion});
  points.push_back({"lpa", lpa});
  points.push_back({"rpa", rpa});
  if (auto s = addTenTwenty(caster, nasion, lpa, rpa, inion, points); !s.ok()) return s.error();
  return points;
}

}  // namespace nasion::sim
