// fitHeadToFace on a face made from the MakeHuman head itself (known weights, another pose):
// the fit matches the face, and the result is a complete, valid PHM in S_head.
#include <gtest/gtest.h>

#include <cmath>

#include "nasion/tracking/enroll/FaceFit.hpp"

namespace nasion::enroll {
namespace {

const std::string kDir = std::string(NASION_ASSETS_DIR) + "/makehuman-head";

TEST(FaceFit, MakeHumanFaceGivesACompletePhm) {
  auto h = loadMakeHuman(kDir);
  ASSERT_TRUE(h.ok()) << h.error().message;
  std::vector<double> w(h->targets.size(), 0.0);
  FitOptions o;
  const std::pair<const char*, double> truth[] = {
      {"nose/nose-flaring-incr", 0.6}, {"head/head-oval", 0.4}, {"chin/chin-width-incr", 0.5}};
  for (const auto& [name, value] : truth) {
    const int k = h->find(name);
    ASSERT_GE(k, 0) << name;
    w[static_cast<std::size_t>(k)] = value;
    o.activeTargets.push_back(k);
  }
  // The scan: the face (in front of the eyes less 25 mm) of that head, scaled by 1.05 and seen
  // in a camera-like frame.
  const Eigen::Vector3d le = h->joint("joint-l-eye")->cast<double>();
  const Eigen::Vector3d re = h->joint("joint-r-eye")->cast<double>();
  const std::vector<Eigen::Vector3f> shaped = h->shape(w);
  core::Vec6 xi;
  xi << 20, -40, 600, 2.9, 0.1, -0.2;
  const core::Se3 cam_T_head = core::Se3::exp(xi);
  const double s = 1.05;
  FaceScan scan;
  std::vector<std::int64_t> idx(shaped.size(), -1);
  for (std::size_t i = 0; i < shaped.size(); ++i) {
    if (shaped[i].y() < le.y() - 25.0) continue;
    idx[i] = static_cast<std::int64_t>(scan.vertices.size());
    scan.vertices.push_back((cam_T_head * (s * shaped[i].cast<double>())).cast<float>());
  }
  for (const auto& t : h->triangles) {
    if (idx[t[0]] < 0 || idx[t[1]] < 0 || idx[t[2]] < 0) continue;
    scan.triangles.push_back({static_cast<std::uint32_t>(idx[t[0]]),
                              static_cast<std::uint32_t>(idx[t[1]]),
                              static_cast<std::uint32_t>(idx[t[2]])});
  }
  // Landmarks by group: eye contours 11 mm in front of the eyeballs, the mouth 70 mm below the
  // eyes, the nasion between the eyes; the rest on the midline.
  std::array<core::Vec3, phm::kLandmarkCount> lm;
  const core::Vec3 eyes = 0.5 * (le + re);
  for (std::size_t i = 0; i < lm.size(); ++i) lm[i] = eyes + core::Vec3(0, 20, -30);
  for (std::size_t i = 36; i <= 41; ++i) lm[i] = re + core::Vec3(0, 11, 0);
  for (std::size_t i = 42; i <= 47; ++i) lm[i] = le + core::Vec3(0, 11, 0);
  for (std::size_t i = 48; i <= 67; ++i) lm[i] = eyes + core::Vec3(0, 15, -70);
  lm[27] = eyes + core::Vec3(0, 20, 5);
  for (auto& p : lm) p = cam_T_head * (s * p);
  scan.landmarks = lm;

  auto r = fitHeadToFace(*h, scan, "mh-test", o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->report.fit.scale, s, 0.01);
  EXPECT_LT(r->report.faceRmsMm, 0.2);
  EXPECT_GT(r->report.faceCoverage, 0.98);
  for (const auto& [name, value] : truth)
    EXPECT_NEAR(r->report.fit.weights[static_cast<std::size_t>(h->find(name))], value, 0.1) << name;
  const phm::HeadModel& m = r->model;
  // S_head: the nasion at the origin (landmark 27 lies on the surface within a few mm), the right
  // eye to +x, the face to +y, the crown up.
  const phm::NamedPoint* nas = m.find("nasion");
  ASSERT_NE(nas, nullptr);
  EXPECT_LT(nas->pMm.norm(), 25.0);
  const phm::NamedPoint *cz = m.find("Cz"), *c3 = m.find("C3"), *c4 = m.find("C4"),
                        *f3 = m.find("F3"), *oz = m.find("Oz");
  ASSERT_TRUE(cz && c3 && c4 && f3 && oz);
  EXPECT_GT(cz->pMm.z(), 60);
  EXPECT_LT(c3->pMm.x(), -30);
  EXPECT_GT(c4->pMm.x(), 30);
  EXPECT_GT(f3->pMm.y(), oz->pMm.y() + 80);
  EXPECT_EQ(m.points.size(), 25u);
  std::size_t face = 0;
  for (auto f : m.faceMask) face += f;
  EXPECT_GT(face, 500u);
  // A valid file.
  auto bytes = phm::serializePhm(m);
  ASSERT_TRUE(bytes.ok()) << bytes.error().message;
  auto back = phm::parsePhm(*bytes, "fit.phm");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_NE(back->provenance.find("\"source\":\"face-scan\""), std::string::npos);
}

}  // namespace
}  // namespace nasion::enroll
