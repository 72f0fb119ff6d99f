#include "nasion/tracking/landmarks/Landmarks.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "AllocationCounter.hpp"

namespace nasion::landmarks {
namespace {

const std::string kFace = std::string(NASION_TEST_DATA_DIR) + "/faces/astronaut.png";

Detector& detector() {
  static auto d = Detector::create();
  EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error().message);
  return **d;
}

TEST(Landmarks, FindsTheFaceAndItsSixtyEightPoints) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->width, 512);
  const auto faces = detector().detect(img->view());
  ASSERT_EQ(faces.size(), 1u);
  const Face& f = faces[0];
  EXPECT_GT(f.score, 0.5);
  EXPECT_FALSE(
      detector().detect(img->view(), 0, 0.0).empty());  // permissive threshold: weak hits too
  // The face is in the upper middle of the portrait (about x 170-280, y 60-180).
  EXPECT_GT(f.box.x, 140);
  EXPECT_LT(f.box.x + f.box.width, 310);
  EXPECT_GT(f.box.y, 40);
  EXPECT_LT(f.box.y + f.box.height, 220);
  // Anatomy: the nose tip (30) between the eyes' outer corners (36, 45) and above the mouth (51,
  // 57).
  const Point l = f.points[36], r = f.points[45], nose = f.points[30], upperLip = f.points[51],
              chin = f.points[8];
  EXPECT_LT(l.x, nose.x);
  EXPECT_LT(nose.x, r.x);
  EXPECT_LT((l.y + r.y) / 2, nose.y);
  EXPECT_LT(nose.y, upperLip.y);
  EXPECT_LT(upperLip.y, chin.y);
  const double eyeDistance = std::hypot(r.x - l.x, r.y - l.y);
  EXPECT_GT(eyeDistance, 30);
  EXPECT_LT(eyeDistance, 80);
}

TEST(Landmarks, UpsampledDetectionReportsOriginalPixels) {
  // Regression: the box found in the upsampled image was once mapped back about its centre
  // (dlib's drectangle operator/), so points landed ~200 px off.
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  const auto plain = detector().detect(img->view(), 0);
  const auto up = detector().detect(img->view(), 1);
  ASSERT_FALSE(plain.empty());
  ASSERT_FALSE(up.empty());
  EXPECT_NEAR(up[0].box.x, plain[0].box.x, 10);
  EXPECT_NEAR(up[0].box.y, plain[0].box.y, 10);
  EXPECT_NEAR(up[0].box.width, plain[0].box.width, 12);
  for (std::size_t i : {30u, 36u, 45u, 48u, 54u})
    EXPECT_NEAR(std::hypot(up[0].points[i].x - plain[0].points[i].x,
                           up[0].points[i].y - plain[0].points[i].y),
                0.0, 4.0)
        << "point " << i;
}

// The portrait rotated by deg about its centre (bilinear), and the map of original points into it.
GrayImage rotated(const GrayImage& g, double deg, double& c, double& sn) {
  const double a = deg * M_PI / 180;
  c = std::cos(a);
  sn = std::sin(a);
  GrayImage out = g;
  const double cx = 0.5 * (g.width - 1), cy = 0.5 * (g.height - 1);
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      // Inverse map: output pixel -> source.
      const double sx = c * (x - cx) + sn * (y - cy) + cx, sy = -sn * (x - cx) + c * (y - cy) + cy;
      const int x0 = static_cast<int>(std::floor(sx)), y0 = static_cast<int>(std::floor(sy));
      double v = 128;
      if (x0 >= 0 && y0 >= 0 && x0 + 1 < g.width && y0 + 1 < g.height) {
        const double fx = sx - x0, fy = sy - y0;
        const auto px = [&](int xx, int yy) {
          return g.pixels[static_cast<std::size_t>(yy) * g.width + xx];
        };
        v = (px(x0, y0) * (1 - fx) + px(x0 + 1, y0) * fx) * (1 - fy) +
            (px(x0, y0 + 1) * (1 - fx) + px(x0 + 1, y0 + 1) * fx) * fy;
      }
      out.pixels[static_cast<std::size_t>(y) * g.width + x] = static_cast<std::uint8_t>(v + 0.5);
    }
  }
  return out;
}

TEST(Landmarks, RolledFacesAreFoundAndFittedUpright) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  const Face upright = detector().detect(img->view())[0];
  for (const double deg : {30.0, -30.0, 50.0, -50.0}) {
    double c = 0, sn = 0;
    const GrayImage r = rotated(*img, deg, c, sn);
    const double cx = 0.5 * (img->width - 1), cy = 0.5 * (img->height - 1);
    const auto map = [&](Point p) {  // original -> rotated image
      return Point{static_cast<float>(c * (p.x - cx) - sn * (p.y - cy) + cx),
                   static_cast<float>(sn * (p.x - cx) + c * (p.y - cy) + cy)};
    };
    const auto faces = detector().detect(r.view(), 0, 0.3, 60.0f);
    ASSERT_EQ(faces.size(), 1u) << deg;
    double worst = 0;
    for (std::size_t i : {30u, 36u, 45u, 48u, 54u}) {
      const Point t = map(upright.points[i]);
      worst = std::max(worst, static_cast<double>(std::hypot(faces[0].points[i].x - t.x,
                                                             faces[0].points[i].y - t.y)));
    }
    EXPECT_LT(worst, 6.0) << deg;
    EXPECT_NEAR(eyeLineRollDeg(faces[0]), eyeLineRollDeg(upright) + deg, 4.0);
    // fit() at the detected roll reproduces the points.
    const Face f = detector().fit(r.view(), faces[0].box, faces[0].rollDeg);
    for (std::size_t i : {30u, 36u, 45u}) {
      const Point t = map(upright.points[i]);
      EXPECT_LT(std::hypot(f.points[i].x - t.x, f.points[i].y - t.y), 6.0) << deg << " point " << i;
    }
  }
}

Detector& blazeDetector() {
  static auto d = Detector::create(kDefaultModel, defaultBlazeFaceModel());
  EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error().message);
  return **d;
}

TEST(Landmarks, BlazeFaceAcquiresTheSameFaceAsHogUprightAndRolled) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  const Face hog = detector().detect(img->view())[0];
  for (const double deg : {0.0, 30.0, -30.0}) {
    double c = 1, sn = 0;
    const GrayImage r = deg == 0.0 ? *img : rotated(*img, deg, c, sn);
    const double cx = 0.5 * (img->width - 1), cy = 0.5 * (img->height - 1);
    const auto map = [&](Point p) {
      return Point{static_cast<float>(c * (p.x - cx) - sn * (p.y - cy) + cx),
                   static_cast<float>(sn * (p.x - cx) + c * (p.y - cy) + cy)};
    };
    const auto faces = blazeDetector().detect(r.view(), 0, 0.3, 40.0f);
    ASSERT_EQ(faces.size(), 1u) << deg;
    EXPECT_GE(faces[0].score, kBlazeMinScore) << "found by BlazeFace, not the HOG fallback";
    // BlazeFace's eye key points give only a coarse roll; the fitted eye line is what counts.
    EXPECT_NEAR(eyeLineRollDeg(faces[0]), eyeLineRollDeg(hog) + deg, 4.0) << deg;
    double worst = 0;
    for (std::size_t i : {30u, 36u, 45u, 48u, 54u}) {
      const Point t = map(hog.points[i]);
      worst = std::max(worst, static_cast<double>(std::hypot(faces[0].points[i].x - t.x,
                                                             faces[0].points[i].y - t.y)));
    }
    EXPECT_LT(worst, 6.0) << deg;
  }
  // No face: BlazeFace finds none, and neither does the HOG fallback.
  GrayImage flat;
  flat.width = 640;
  flat.height = 360;
  flat.pixels.assign(640 * 360, 128);
  EXPECT_TRUE(blazeDetector().detect(flat.view()).empty());
  EXPECT_FALSE(Detector::create(kDefaultModel, "/nonexistent/blazeface.onnx").ok());
}

TEST(Landmarks, AllocationFreeFitEqualsDlibsPredictor) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  struct Restore {
    ~Restore() { detector().setNormalisation(true); }
  } restore;
  detector().setNormalisation(false);  // dlib's own evaluation
  const Face f = detector().detect(img->view())[0];
  // Several boxes around the face, including shifted and scaled ones.
  for (const Box b : {f.box, Box{f.box.x + 7, f.box.y - 5, f.box.width * 1.1f, f.box.height * 1.1f},
                      Box{f.box.x - 9, f.box.y + 4, f.box.width * 0.9f, f.box.height * 0.95f}}) {
    const Face ours = detector().fit(img->view(), b);
    const Face ref = detector().fitDlib(img->view(), b);
    double worst = 0;
    for (std::size_t i = 0; i < kPointCount; ++i)
      worst = std::max(worst, static_cast<double>(std::max(
                                  std::abs(std::round(ours.points[i].x) - ref.points[i].x),
                                  std::abs(std::round(ours.points[i].y) - ref.points[i].y))));
    // dlib rounds its output to whole pixels; rounded, ours is the same point.
    EXPECT_LE(worst, 1.0);
  }
}

TEST(Landmarks, FitDoesNotAllocate) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  const Box b = detector().detect(img->view())[0].box;
  (void)detector().fit(img->view(), b, 12.0f);  // warm-up
  const test::AllocationScope scope;
  float sink = 0;
  for (int i = 0; i < 100; ++i)
    sink += detector().fit(img->view(), b, static_cast<float>(i % 30) - 15.0f).points[30].x;
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_GT(sink, 0.0f);
}

TEST(Landmarks, FitInAKnownBoxAgreesWithDetection) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  const auto faces = detector().detect(img->view());
  ASSERT_FALSE(faces.empty());
  const Face fit = detector().fit(img->view(), faces[0].box);
  double worst = 0;
  for (std::size_t i = 0; i < kPointCount; ++i) {
    worst =
        std::max(worst, static_cast<double>(std::hypot(fit.points[i].x - faces[0].points[i].x,
                                                       fit.points[i].y - faces[0].points[i].y)));
  }
  EXPECT_LT(worst, 1.5);  // same box, same predictor: the same points up to box rounding
}

TEST(Landmarks, NoFaceInAFlatImageAndClearErrors) {
  GrayImage flat;
  flat.width = 320;
  flat.height = 240;
  flat.pixels.assign(320 * 240, 128);
  EXPECT_TRUE(detector().detect(flat.view()).empty());
  const auto bad = loadGray("/nonexistent/face.png");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("/nonexistent/face.png"), std::string::npos);
  const auto model = Detector::create("/nonexistent/model.dat");
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.error().message.find("cannot load the 68-point shape predictor"),
            std::string::npos);
}

TEST(Landmarks, SubsetsFollowTheStudysAblation) {
  EXPECT_EQ(subsetIndices(Subset::EyesNose).size(), 21u);
  EXPECT_EQ(subsetIndices(Subset::EyesNoseBrows).size(), 31u);
  EXPECT_EQ(subsetIndices(Subset::EyesNoseBrowsMouth).size(), 51u);
  EXPECT_EQ(subsetIndices(Subset::All).size(), 68u);
  EXPECT_EQ(subsetIndices(Subset::EyesNose)[0], 27);  // nose bridge first
}

// The portrait under dim light: every pixel times `gain` (as a shorter exposure or a darker room
// gives, on 8 bits), with sensor-like noise.
GrayImage dimmed(const GrayImage& g, double gain, double noise) {
  GrayImage d = g;
  std::uint64_t x = 88172645463325252ull;
  for (std::uint8_t& p : d.pixels) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    const double n = (static_cast<double>(x % 2001) / 1000.0 - 1.0) * noise;
    p = static_cast<std::uint8_t>(std::clamp(std::lround(p * gain + n), 0l, 255l));
  }
  return d;
}

double worstKeyPointPx(const Face& a, const Face& b) {
  double worst = 0;
  for (const std::size_t i : {30u, 36u, 39u, 42u, 45u, 48u, 54u})
    worst = std::max(worst, static_cast<double>(std::hypot(a.points[i].x - b.points[i].x,
                                                           a.points[i].y - b.points[i].y)));
  return worst;
}

// Photometric normalisation: the shape predictor fits a dim face in its box as it fits the
// well-exposed one (a gain from the box's own contrast); a well-exposed face is not touched.
TEST(Landmarks, ADimFaceIsFittedAsTheWellExposedOne) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  const Face ref = detector().detect(img->view())[0];
  const Face again = detector().fit(img->view(), ref.box);
  EXPECT_EQ(again.gain, 1.0f) << "a well-exposed face keeps dlib's evaluation";
  for (const double g : {0.35, 0.2, 0.12}) {
    SCOPED_TRACE(g);
    const GrayImage dim = dimmed(*img, g, 2.0);
    const Face normalised = detector().fit(dim.view(), ref.box);
    detector().setNormalisation(false);
    const Face raw = detector().fit(dim.view(), ref.box);
    detector().setNormalisation(true);
    std::printf(
        "[ figure ] exposure x%.2f: gain %.2f, key points within %.2f px of the "
        "well-exposed fit (%.2f px without the normalisation)\n",
        g, static_cast<double>(normalised.gain), worstKeyPointPx(normalised, again),
        worstKeyPointPx(raw, again));
    EXPECT_GT(normalised.gain, 1.5f);
    EXPECT_LT(worstKeyPointPx(normalised, again), 3.0);
    // Where dlib alone still copes (0.35), no worse; below, better.
    if (g < 0.3) {
      EXPECT_LT(worstKeyPointPx(normalised, again), worstKeyPointPx(raw, again));
    }
    EXPECT_LT(worstKeyPointPx(normalised, again), worstKeyPointPx(raw, again) + 0.3);
  }
}

// BlazeFace on a dim frame and on a small, far face: the normalised search (CLAHE, then squares of
// half the side) finds what the plain one does not.
TEST(Landmarks, BlazeFaceFindsDimAndSmallFaces) {
  const auto img = loadGray(kFace);
  ASSERT_TRUE(img.ok());
  Detector& det = blazeDetector();
  const Face ref = det.detect(img->view())[0];
  // A 640x360 frame (a 720p frame at half resolution) with the portrait shrunk to a third in a
  // corner: the face about 35 px wide, dim.
  GrayImage frame;
  frame.width = 640;
  frame.height = 360;
  frame.pixels.assign(640 * 360, 40);
  const int x0 = 420, y0 = 40;
  for (int y = 0; y < img->height / 3; ++y)
    for (int x = 0; x < img->width / 3; ++x)
      frame.pixels[static_cast<std::size_t>((y0 + y) * 640 + x0 + x)] =
          img->pixels[static_cast<std::size_t>(3 * y * img->width + 3 * x)];
  const GrayImage dim = dimmed(frame, 0.4, 1.5);
  const auto found = det.detect(dim.view(), 0, 0.3, 40.0f);
  det.setNormalisation(false);
  const auto plain = det.detect(dim.view(), 0, 0.3, 40.0f);
  det.setNormalisation(true);
  std::printf(
      "[ figure ] a 35 px face at exposure x0.4 in a 640x360 frame: %s normalised, %s "
      "without\n",
      found.empty() ? "not found" : "found", plain.empty() ? "not found" : "found");
  ASSERT_FALSE(found.empty());
  // Where the portrait's face is, shrunk: its nose within 6 px.
  const double nx = x0 + ref.points[30].x / 3, ny = y0 + ref.points[30].y / 3;
  EXPECT_LT(std::hypot(found[0].points[30].x - nx, found[0].points[30].y - ny), 6.0);
}

}  // namespace
}  // namespace nasion::landmarks
