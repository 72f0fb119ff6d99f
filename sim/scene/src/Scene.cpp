#include "nasion/sim/scene/Scene.hpp"

#include <cmath>
#include <numbers>

namespace nasion::sim {

namespace {

OccluderMesh ellipsoid(const Eigen::Vector3f& semi, const Eigen::Vector3f& rgb) {
  OccluderMesh b;
  constexpr int kRings = 16, kSegs = 24;
  for (int r = 0; r <= kRings; ++r) {
    const double th = std::numbers::pi * r / kRings;
    for (int s = 0; s < kSegs; ++s) {
      const double ph = 2 * std::numbers::pi * s / kSegs;
      const Eigen::Vector3f u(static_cast<float>(std::sin(th) * std::cos(ph)),
                              static_cast<float>(std::cos(th)),
                              static_cast<float>(std::sin(th) * std::sin(ph)));
      b.positions.push_back(u.cwiseProduct(semi));
      b.normals.push_back(u.cwiseQuotient(semi).normalized());
      b.albedo.push_back(rgb);
    }
  }
  for (int r = 0; r < kRings; ++r) {
    for (int s = 0; s < kSegs; ++s) {
      const auto i = [&](int rr, int ss) {
        return static_cast<std::uint32_t>(rr * kSegs + (ss % kSegs));
      };
      b.triangles.push_back({i(r, s), i(r + 1, s), i(r + 1, s + 1)});
      b.triangles.push_back({i(r, s), i(r + 1, s + 1), i(r, s + 1)});
    }
  }
  return b;
}

}  // namespace

OccluderMesh makeOccluder(Occlusion::Kind kind) {
  return kind == Occlusion::Kind::Hand ? ellipsoid({42, 95, 22}, {205, 150, 125})
                                       : ellipsoid({190, 480, 130}, {55, 70, 95});
}

bool occluderPosition(const Occlusion& oc, double tS, double distanceMm,
                      core::Vec3& positionMm) noexcept {
  if (tS < oc.startS || tS >= oc.startS + oc.durationS) return false;
  const double f = (tS - oc.startS) / oc.durationS;
  positionMm = oc.kind == Occlusion::Kind::Hand
                   ? core::Vec3(177.5 - 260.0 + 520.0 * f, 10.0, distanceMm - 130.0)
                   : core::Vec3(-700.0 + 1755.0 * f, 100.0, 420.0);
  return true;
}

Eigen::Vector3f wallAlbedo(double xMm, double yMm) noexcept {
  double shading = 1.0 + 0.06 * std::sin(xMm / 310.0 + 0.7) * std::cos(yMm / 270.0) +
                   0.03 * std::sin(xMm / 57.0 + yMm / 91.0);
  Eigen::Vector3f base(196, 190, 178);
  if (xMm > -760 && xMm < -660) base = {120, 96, 74};  // door frame
  if (yMm > 820) base = {150, 150, 150};               // skirting board / floor
  if (xMm > 1050 && xMm < 1500 && yMm > -400 && yMm < 100) base = {70, 110, 150};  // a poster
  return base * static_cast<float>(shading);
}

}  // namespace nasion::sim
