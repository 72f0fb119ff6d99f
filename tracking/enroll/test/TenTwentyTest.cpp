// The 10-20 construction on a sphere against its analytic positions.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "TestMeshes.hpp"
#include "nasion/tracking/enroll/TenTwenty.hpp"

namespace nasion::enroll {
namespace {

constexpr double kR = 90.0;
const core::Vec3 kC(3.0, -5.0, 10.0);

core::Vec3 onSphere(const core::Vec3& dir) {
  return kC + kR * dir.normalized();
}

TEST(TenTwenty, SphereMatchesAnalyticPositions) {
  const test::Mesh m = test::icosphere(5, [](const Eigen::Vector3d& d) { return onSphere(d); });
  const Surface s(m.v, m.t);
  Fiducials f;
  f.nasion = onSphere({0, 1, 0});
  f.inion = onSphere({0, -1, 0});
  f.lpa = onSphere({-1, 0, 0});
  f.rpa = onSphere({1, 0, 0});
  EXPECT_LT((tenTwentyCentre(f) - kC).norm(), 1e-9);
  auto pts = placeTenTwenty(s, f);
  ASSERT_TRUE(pts.ok()) << pts.error().message;
  ASSERT_EQ(pts->size(), 21u);

  const double pi = std::numbers::pi;
  std::map<std::string, core::Vec3> want;
  // Midline: from the nasion (+y) over the vertex (+z), f * 180 deg.
  const char* mid[] = {"Fpz", "Fz", "Cz", "Pz", "Oz"};
  for (int k = 0; k < 5; ++k) {
    const double a = (0.1 + 0.2 * k) * pi;
    want[mid[k]] = onSphere({0, std::cos(a), std::sin(a)});
  }
  // Coronal: from lpa (-x) over the vertex.
  const std::pair<const char*, double> cor[] = {{"T7", 0.1}, {"C3", 0.3}, {"C4", 0.7}, {"T8", 0.9}};
  for (const auto& [name, fr] : cor)
    want[name] = onSphere({-std::cos(fr * pi), 0, std::sin(fr * pi)});
  // Circumference: the circle through Fpz, T7, Oz, T8, at 18 deg (10 % of 180) above the
  // equator; equal arcs are equal azimuths, from the front (+y) towards the left (-x).
  const double el = 0.1 * pi;
  const std::pair<const char*, double> circ[] = {{"Fp1", 0.05}, {"F7", 0.15}, {"P7", 0.35},
                                                 {"O1", 0.45},  {"O2", 0.55}, {"P8", 0.65},
                                                 {"F8", 0.85},  {"Fp2", 0.95}};
  for (const auto& [name, fr] : circ) {
    const double az = 2 * pi * fr;
    want[name] =
        onSphere({-std::cos(el) * std::sin(az), std::cos(el) * std::cos(az), std::sin(el)});
  }
  const auto dirOf = [&](const char* n) { return (want[n] - kC).normalized(); };
  want["F3"] = onSphere(dirOf("Fz") + dirOf("F7") + dirOf("Fp1") + dirOf("C3"));
  want["F4"] = onSphere(dirOf("Fz") + dirOf("F8") + dirOf("Fp2") + dirOf("C4"));
  want["P3"] = onSphere(dirOf("Pz") + dirOf("P7") + dirOf("O1") + dirOf("C3"));
  want["P4"] = onSphere(dirOf("Pz") + dirOf("P8") + dirOf("O2") + dirOf("C4"));

  // Sanity of the analytic layout itself: F3 is left (-x), frontal (+y), superior.
  EXPECT_LT(want["F3"].x() - kC.x(), -20);
  EXPECT_GT(want["F3"].y() - kC.y(), 20);
  for (const auto& p : *pts) {
    ASSERT_TRUE(want.count(p.name)) << p.name;
    // The mesh's facets sit at most 0.05 mm inside the sphere; the arc's 240 steps are exact
    // to well under that.
    EXPECT_LT((p.pMm - want[p.name]).norm(), 0.3) << p.name;
  }
}

TEST(TenTwenty, SurfaceThatMissesTheScalpIsRefusedByName) {
  // Only the face: a cap of the sphere in front (y > 0.5 R).
  test::Mesh m = test::icosphere(4, [](const Eigen::Vector3d& d) { return onSphere(d); });
  std::vector<Triangle> front;
  for (const Triangle& t : m.t) {
    if (m.v[t[0]].y() - kC.y() > 0.5 * kR && m.v[t[1]].y() - kC.y() > 0.5 * kR &&
        m.v[t[2]].y() - kC.y() > 0.5 * kR)
      front.push_back(t);
  }
  const Surface s(m.v, front);
  Fiducials f;
  f.nasion = onSphere({0, 1, 0});
  f.inion = onSphere({0, -1, 0});
  f.lpa = onSphere({-1, 0, 0});
  f.rpa = onSphere({1, 0, 0});
  auto pts = placeTenTwenty(s, f);
  ASSERT_FALSE(pts.ok());
  EXPECT_NE(pts.error().message.find("midline"), std::string::npos) << pts.error().message;
}

TEST(Surface, ClosestPointAndNormalOnASphere) {
  const test::Mesh m = test::icosphere(4, [](const Eigen::Vector3d& d) { return onSphere(d); });
  const Surface s(m.v, m.t);
  core::Vec3 q, n;
  const core::Vec3 dir = core::Vec3(0.3, -0.5, 0.8).normalized();
  ASSERT_TRUE(s.closest(kC + (kR + 4.0) * dir, 6.0, q, n));
  EXPECT_NEAR((q - kC).norm(), kR, 0.2);
  EXPECT_GT(n.dot(dir), 0.99);  // outward
  EXPECT_FALSE(s.closest(kC + (kR + 10.0) * dir, 6.0, q, n));
  core::Vec3 hit;
  ASSERT_TRUE(s.raycast(kC, dir, hit));
  EXPECT_NEAR((hit - kC).norm(), kR, 0.2);
}

}  // namespace
}  // namespace nasion::enroll
