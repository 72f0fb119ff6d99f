#include "nasion/sim/raster/Raster.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "nasion/sim/scene/Rig.hpp"  // a retail Kinect's lens model

namespace nasion::sim {
namespace {

core::Intrinsics pinhole(int w, int h, double f) {
  core::Intrinsics K;
  K.fx = K.fy = f;
  K.cx = 0.5 * (w - 1);
  K.cy = 0.5 * (h - 1);
  K.width = w;
  K.height = h;
  return K;
}

// A square plane facing the camera, tilted about y, as two triangles.
struct Plane {
  std::vector<Eigen::Vector3f> pts;
  std::vector<Triangle> tris = {{0, 1, 2}, {0, 2, 3}};
};
Plane tiltedPlane(float z, float tilt) {
  Plane p;
  for (const auto& [x, y] :
       {std::pair{-200.f, -200.f}, {200.f, -200.f}, {200.f, 200.f}, {-200.f, 200.f}})
    p.pts.push_back({x, y, z + x * std::tan(tilt)});
  return p;
}

TEST(Raster, DepthIsThePlanesZAndBarycentricsReproduceThePoint) {
  const auto K = pinhole(320, 240, 300);
  Rasterizer r(320, 240, 16);
  const Plane p = tiltedPlane(1000, 0.4f);
  r.draw(p.pts, p.tris, 0, K);
  int covered = 0;
  double worst = 0, worstB = 0;
  for (int y = 0; y < 240; y += 7) {
    for (int x = 0; x < 320; x += 7) {
      const std::size_t i = static_cast<std::size_t>(y) * 320 + x;
      if (r.surface()[i] == kNoSurface) continue;
      ++covered;
      // Ray through the pixel centre meets the plane z = 1000 + x tan(tilt) at:
      const double rx = (x - K.cx) / K.fx, ry = (y - K.cy) / K.fy;
      const double z = 1000.0 / (1.0 - rx * std::tan(0.4));
      worst = std::max(worst, std::abs(r.depthMm()[i] - z));
      // The barycentric point is the surface point on that ray.
      const Triangle& t = p.tris[surfaceTriangle(r.surface()[i])];
      const float b1 = r.bary1()[i], b2 = r.bary2()[i];
      const Eigen::Vector3f q = p.pts[t[0]] * (1 - b1 - b2) + p.pts[t[1]] * b1 + p.pts[t[2]] * b2;
      worstB = std::max(worstB, std::hypot(q.x() / q.z() - rx, q.y() / q.z() - ry) * K.fx);
    }
  }
  EXPECT_GT(covered, 250);  // the plane spans about 120 x 120 px: ~290 samples of the 7-px grid
  EXPECT_LT(worst, 0.05) << "mm";
  EXPECT_LT(worstB, 0.01) << "px";
}

TEST(Raster, NearerSurfaceWinsAndClearResetsOnlyWhatWasDrawn) {
  const auto K = pinhole(200, 200, 200);
  Rasterizer r(200, 200, 16);
  const Plane far = tiltedPlane(1500, 0), near = tiltedPlane(800, 0);
  r.draw(far.pts, far.tris, 1, K);
  r.draw(near.pts, near.tris, 2, K);
  const std::size_t c = 100 * 200 + 100;
  EXPECT_EQ(surfaceMesh(r.surface()[c]), 2);
  EXPECT_NEAR(r.depthMm()[c], 800, 1e-3);
  EXPECT_FALSE(r.dirty().empty());
  r.clear();
  for (std::size_t i = 0; i < 200u * 200u; ++i) ASSERT_EQ(r.surface()[i], kNoSurface);
  EXPECT_TRUE(r.dirty().empty());
}

TEST(Raster, VerticesLandWhereTheKinectLensModelProjectsThem) {
  auto rig = makeRig();
  ASSERT_TRUE(rig.ok()) << rig.error().message;
  const auto K =
      core::colorModeIntrinsics(rig->device[0].color, core::ColorResolution::R1080p).value();
  Rasterizer r(K.width, K.height, 16);
  // A small triangle far off-axis, where distortion is strong.
  const std::vector<Eigen::Vector3f> pts = {{500, 300, 700}, {505, 300, 700}, {500, 305, 700}};
  const std::vector<Triangle> tris = {{0, 1, 2}};
  r.draw(pts, tris, 0, K);
  for (std::size_t i = 0; i < 3; ++i) {
    core::Vec2 uv;
    ASSERT_TRUE(core::project(K, pts[i].cast<double>(), uv));
    EXPECT_NEAR(r.projected()[i].x(), uv.x(), 1e-3);
    EXPECT_NEAR(r.projected()[i].y(), uv.y(), 1e-3);
    // Pinhole would put it tens of pixels elsewhere: distortion is really applied.
    const double pin = K.fx * pts[i].x() / pts[i].z() + K.cx;
    EXPECT_GT(std::abs(pin - uv.x()), 5.0);
  }
}

}  // namespace
}  // namespace nasion::sim
