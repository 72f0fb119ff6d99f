#include "NamedPoints.hpp"

#include "nasion/tracking/enroll/TenTwenty.hpp"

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
  // The 10-20 positions by the implementation the enrolled models use (tracking/enroll).
  const enroll::Surface scalp(positions, triangles);
  auto tenTwenty = enroll::placeTenTwenty(scalp, {nasion, inion, lpa, rpa});
  if (!tenTwenty.ok()) return core::makeError("head scan: " + tenTwenty.error().message);
  points.insert(points.end(), tenTwenty->begin(), tenTwenty->end());
  return points;
}

}  // namespace nasion::sim
