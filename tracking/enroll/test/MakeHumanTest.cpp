// The MakeHuman head of assets/: loading, and the fit recovering known weights and a known
// similarity from a surface made with them.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "nasion/tracking/enroll/MakeHuman.hpp"

namespace nasion::enroll {
namespace {

const std::string kDir = std::string(NASION_ASSETS_DIR) + "/makehuman-head";

TEST(MakeHuman, LoadsTheHeadInSHeadAxes) {
  auto h = loadMakeHuman(kDir);
  ASSERT_TRUE(h.ok()) << h.error().message;
  EXPECT_GT(h->base.size(), 4000u);
  EXPECT_GT(h->targets.size(), 200u);
  // RAS and mm: the head is 14-20 cm wide, its face (the most anterior point, the nose tip) in
  // front, the crown on top.
  Eigen::Vector3f lo = h->base[0], hi = h->base[0];
  for (const auto& v : h->base) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  EXPECT_GT(hi.x() - lo.x(), 140);
  EXPECT_LT(hi.x() - lo.x(), 200);
  std::size_t front = 0;
  for (std::size_t i = 0; i < h->base.size(); ++i) {
    if (h->base[i].y() > hi.y() - 1) front = i;
  }
  EXPECT_NEAR(h->base[front].x(), 0, 5);  // the nose tip is on the midline
  // Triangles face outwards: the signed volume about the centroid is positive (the neck is open,
  // which changes its size but not its sign).
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : h->base) c += v.cast<double>() / static_cast<double>(h->base.size());
  double vol = 0;
  for (const auto& t : h->triangles) {
    const Eigen::Vector3d a = h->base[t[0]].cast<double>() - c,
                          b = h->base[t[1]].cast<double>() - c,
                          d = h->base[t[2]].cast<double>() - c;
    vol += a.dot(b.cross(d));
  }
  EXPECT_GT(vol, 0);
}

TEST(MakeHuman, BadTargetLineIsNamed) {
  const std::string dir = std::string(::testing::TempDir()) + "/mh-bad";
  std::filesystem::create_directories(dir + "/targets/nose");
  for (const char* f : {"/head.obj", "/joints.txt"})
    std::filesystem::copy_file(kDir + f, dir + f,
                               std::filesystem::copy_options::overwrite_existing);
  std::ofstream(dir + "/targets/nose/x.target") << "# c\n1 0 0 0\n99999999 0.1 0 0\n";
  auto h = loadMakeHuman(dir);
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.error().message.find("x.target:3"), std::string::npos) << h.error().message;
}

TEST(MakeHuman, FitRecoversKnownWeightsAndSimilarity) {
  auto h = loadMakeHuman(kDir);
  ASSERT_TRUE(h.ok()) << h.error().message;
  const std::pair<const char*, double> truth[] = {
      {"nose/nose-flaring-incr", 0.7},     {"head/head-oval", 0.5},
      {"chin/chin-width-incr", 0.6},       {"forehead/forehead-scale-vert-incr", 0.4},
      {"mouth/mouth-angles-up", 0.8},      {"nose/nose-base-up", 0.3},
      {"head/head-scale-depth-incr", 0.5}, {"eyebrows/eyebrows-angle-up", 0.6}};
  std::vector<double> w(h->targets.size(), 0.0);
  FitOptions o;
  o.priorWeight = 0.1;
  o.iterations = 60;
  for (const auto& [name, value] : truth) {
    const int k = h->find(name);
    ASSERT_GE(k, 0) << name;
    w[static_cast<std::size_t>(k)] = value;
    o.activeTargets.push_back(k);
  }
  // Four distractors the data do not use: they must stay near 0.
  for (const char* name : {"nose/nose-flaring-decr", "chin/chin-width-decr", "head/head-round",
                           "nose/nose-compression-compress"}) {
    const int k = h->find(name);
    ASSERT_GE(k, 0) << name;
    o.activeTargets.push_back(k);
  }
  const double scale = 1.04;
  core::Vec6 xi;
  xi << 2.0, -3.0, 4.0, 0.03, -0.04, 0.02;
  const core::Se3 T = core::Se3::exp(xi);
  std::vector<Eigen::Vector3f> data = h->shape(w);
  for (auto& v : data) v = (T * (scale * v.cast<double>())).cast<float>();
  const Surface surface(data, h->triangles);
  const std::vector<std::uint8_t> mask(h->base.size(), 1);
  auto fit = fitLinearHead(*h, mask, surface, core::Se3(), o);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_NEAR(fit->scale, scale, 2e-3);
  EXPECT_LT((fit->data_T_model.translation() - T.translation()).norm(), 0.5);
  for (const auto& [name, value] : truth)
    EXPECT_NEAR(fit->weights[static_cast<std::size_t>(h->find(name))], value, 0.08) << name;
  for (const char* name : {"nose/nose-flaring-decr", "chin/chin-width-decr", "head/head-round",
                           "nose/nose-compression-compress"})
    EXPECT_NEAR(fit->weights[static_cast<std::size_t>(h->find(name))], 0.0, 0.08) << name;
  EXPECT_LT(fit->rmsMm, 0.1);
  EXPECT_GT(fit->inlierFraction, 0.95);
}

}  // namespace
}  // namespace nasion::enroll
