// The only translation unit that includes dlib's headers (they are heavy): keep it that way.
#include <dlib/image_io.h>
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>

#include <fstream>

#include "BlazeFace.hpp"
#include "Ert.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"

// dlib's shape_predictor serialisation, read into nasion's own (flat) model: the layouts of
// dlib::impl::split_feature and regression_tree, deserialised with dlib's primitives (ADL).
namespace nasion_ertio {
struct Split {
  unsigned long idx1 = 0, idx2 = 0;
  float thresh = 0;
};
inline void deserialize(Split& s, std::istream& in) {
  dlib::deserialize(s.idx1, in);
  dlib::deserialize(s.idx2, in);
  dlib::deserialize(s.thresh, in);
}
struct Tree {
  std::vector<Split> splits;
  std::vector<dlib::matrix<float, 0, 1>> leaves;
};
inline void deserialize(Tree& t, std::istream& in) {
  dlib::deserialize(t.splits, in);
  dlib::deserialize(t.leaves, in);
}
}  // namespace nasion_ertio

namespace nasion::landmarks {

using core::makeError;

namespace {
constexpr std::uint8_t kEyesNose[] = {27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37,
                                      38, 39, 40, 41, 42, 43, 44, 45, 46, 47};
constexpr std::uint8_t kEyesNoseBrows[] = {17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27,
                                           28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38,
                                           39, 40, 41, 42, 43, 44, 45, 46, 47};
constexpr std::uint8_t kEyesNoseBrowsMouth[] = {17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29,
                                                30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42,
                                                43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55,
                                                56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 66, 67};
constexpr auto kAll = [] {
  std::array<std::uint8_t, kPointCount> a{};
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = static_cast<std::uint8_t>(i);
  return a;
}();
}  // namespace

std::span<const std::uint8_t> subsetIndices(Subset s) noexcept {
  switch (s) {
    case Subset::EyesNose:
      return kEyesNose;
    case Subset::EyesNoseBrows:
      return kEyesNoseBrows;
    case Subset::EyesNoseBrowsMouth:
      return kEyesNoseBrowsMouth;
    case Subset::All:
      return kAll;
  }
  return kAll;
}

struct Detector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  std::unique_ptr<detail::BlazeFace> blaze;  // the fast detector, when its model was given
  std::string modelPath;
  std::unique_ptr<dlib::shape_predictor> reference;  // dlib's own, loaded only by fitDlib()
  detail::ErtModel ert;
  std::unique_ptr<detail::ErtFitter> fitter;
  dlib::array2d<unsigned char> image;  // reused: resized only when the frame size changes
  bool normalise = true;               // setNormalisation()

  void load(const GrayView& v) {
    if (image.nc() != v.width || image.nr() != v.height) image.set_size(v.height, v.width);
    for (int y = 0; y < v.height; ++y) {
      std::memcpy(&image[y][0],
                  v.data + static_cast<std::size_t>(y) * static_cast<std::size_t>(v.stride),
                  static_cast<std::size_t>(v.width));
    }
  }

  Face toFace(const dlib::full_object_detection& d, double score) const {
    Face f;
    const dlib::rectangle r = d.get_rect();
    f.box = {static_cast<float>(r.left()), static_cast<float>(r.top()),
             static_cast<float>(r.width()), static_cast<float>(r.height())};
    f.score = score;
    for (std::size_t i = 0; i < kPointCount && i < d.num_parts(); ++i) {
      f.points[i] = {static_cast<float>(d.part(static_cast<unsigned long>(i)).x()),
                     static_cast<float>(d.part(static_cast<unsigned long>(i)).y())};
    }
    return f;
  }
};

Detector::Detector(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
Detector::~Detector() = default;

core::Expected<std::unique_ptr<Detector>> Detector::create(const std::string& modelPath,
                                                           const std::string& blazeFacePath) {
  auto impl = std::make_unique<Impl>();
  impl->modelPath = modelPath;
  if (!blazeFacePath.empty()) {
    auto b = detail::BlazeFace::load(blazeFacePath);
    if (!b.ok()) return b.error();
    impl->blaze = std::move(b.value());
  }
  try {
    std::ifstream in(modelPath, std::ios::binary);
    if (!in)
      return makeError(modelPath +
                       ": cannot load the 68-point shape predictor: cannot open the file");
    int version = 0;
    dlib::deserialize(version, in);
    if (version != 1)
      return makeError(modelPath + ": shape predictor format version " + std::to_string(version) +
                       ", expected 1");
    dlib::matrix<float, 0, 1> initial;
    std::vector<std::vector<nasion_ertio::Tree>> forests;
    std::vector<std::vector<unsigned long>> anchors;
    std::vector<std::vector<dlib::vector<float, 2>>> deltas;
    dlib::deserialize(initial, in);
    dlib::deserialize(forests, in);
    dlib::deserialize(anchors, in);
    dlib::deserialize(deltas, in);
    detail::ErtModel& m = impl->ert;
    m.parts = static_cast<std::size_t>(initial.size()) / 2;
    if (m.parts != kPointCount)
      return makeError(modelPath + ": the shape predictor has " + std::to_string(m.parts) +
                       " points, expected 68");
    if (forests.size() != anchors.size() || forests.size() != deltas.size())
      return makeError(modelPath + ": inconsistent cascade sizes");
    m.initialShape.assign(initial.begin(), initial.end());
    for (std::size_t l = 0; l < forests.size(); ++l) {
      detail::ErtModel::Level level;
      if (anchors[l].size() != deltas[l].size())
        return makeError(modelPath + ": inconsistent feature sizes");
      for (std::size_t i = 0; i < anchors[l].size(); ++i) {
        if (anchors[l][i] >= m.parts) return makeError(modelPath + ": feature anchor out of range");
        level.anchor.push_back(static_cast<std::uint32_t>(anchors[l][i]));
        level.delta.push_back(deltas[l][i].x());
        level.delta.push_back(deltas[l][i].y());
      }
      for (const auto& t : forests[l]) {
        if (t.leaves.size() != t.splits.size() + 1)
          return makeError(modelPath + ": a tree is not complete");
        detail::ErtModel::Tree tree;
        tree.firstSplit = static_cast<std::uint32_t>(level.splits.size());
        tree.splitCount = static_cast<std::uint32_t>(t.splits.size());
        tree.firstLeaf = static_cast<std::uint32_t>(level.leaves.size() / (2 * m.parts));
        for (const auto& sp : t.splits) {
          if (sp.idx1 >= anchors[l].size() || sp.idx2 >= anchors[l].size())
            return makeError(modelPath + ": split feature out of range");
          level.splits.push_back({static_cast<std::uint32_t>(sp.idx1),
                                  static_cast<std::uint32_t>(sp.idx2), sp.thresh});
        }
        for (const auto& leaf : t.leaves) {
          if (static_cast<std::size_t>(leaf.size()) != 2 * m.parts)
            return makeError(modelPath + ": leaf of the wrong size");
          level.leaves.insert(level.leaves.end(), leaf.begin(), leaf.end());
        }
        level.trees.push_back(tree);
      }
      m.maxFeatures = std::max(m.maxFeatures, level.anchor.size());
      m.levels.push_back(std::move(level));
    }
  } catch (const std::exception& e) {
    return makeError(modelPath + ": cannot load the 68-point shape predictor: " + e.what());
  }
  impl->fitter = std::make_unique<detail::ErtFitter>(impl->ert);
  return std::unique_ptr<Detector>(new Detector(std::move(impl)));
}

bool Detector::detectBlazeFace(const GrayView& v, float maxRollDeg, Face& out) {
  Impl& m = *m_impl;
  detail::BlazeHit hit;
  if (m.blaze && m.blaze->detect(v, kBlazeMinScore, hit)) {
    // dlib's box from BlazeFace's (tests/bench/bench_detect, median over upright renders: the
    // centre 0.054 widths to the right, the same width within 2 %), at the eye line's roll.
    const float side = 0.981f * hit.width;
    const Box box{hit.cx + 0.054f * hit.width - 0.5f * side,
                  hit.cy - 0.005f * hit.width - 0.5f * side, side, side};
    // BlazeFace's eye key points are coarse (a pixel of its 128x128 input; about +-12 deg of
    // roll on the astronaut portrait): the fit starts upright unless the face is clearly rolled,
    // and the caller's upright re-fit takes the eye line from the fitted points.
    float roll = static_cast<float>(
        std::atan2(hit.leftEye[1] - hit.rightEye[1], hit.leftEye[0] - hit.rightEye[0]) * 180.0 /
        3.14159265358979323846);
    if (std::abs(roll) < 15.0f) roll = 0.0f;
    if (std::abs(roll) <= std::max(maxRollDeg, 15.0f)) {
      out = fit(v, box, roll);
      out.score = hit.score;
      out.fromBlazeFace = true;
      return true;
    }
  }
  return false;
}

std::vector<Face> Detector::detect(const GrayView& v, int upsample, double minScore,
                                   float maxRollDeg) {
  Face f;
  if (detectBlazeFace(v, maxRollDeg, f)) return {f};
  return detectHog(v, upsample, minScore, maxRollDeg);
}

std::vector<Face> Detector::detectEvery(const GrayView& v, int upsample, double minScore,
                                        float maxRollDeg) {
  std::vector<Face> hog = detectHog(v, upsample, minScore, maxRollDeg);
  Face f;
  if (!detectBlazeFace(v, maxRollDeg, f)) return hog;
  // BlazeFace's face first; HOG's faces elsewhere after it (one whose box centre lies in
  // BlazeFace's box is the same face).
  std::vector<Face> all{f};
  for (const Face& h : hog) {
    const float cx = h.box.x + 0.5f * h.box.width, cy = h.box.y + 0.5f * h.box.height;
    if (cx >= f.box.x && cx <= f.box.x + f.box.width && cy >= f.box.y &&
        cy <= f.box.y + f.box.height)
      continue;
    all.push_back(h);
  }
  return all;
}

std::vector<Face> Detector::detectHog(const GrayView& v, int upsample, double minScore,
                                      float maxRollDeg) {
  Impl& m = *m_impl;
  m.load(v);
  const auto run = [&](const dlib::array2d<unsigned char>& img, float rollDeg,
                       const dlib::point_transform_affine* toOriginal) {
    dlib::array2d<unsigned char> up;
    if (upsample > 0) {
      dlib::assign_image(up, img);
      for (int i = 0; i < upsample; ++i) dlib::pyramid_up(up);
    }
    std::vector<dlib::rect_detection> raw;
    m.detector(upsample > 0 ? up : img, raw, 0.0);
    std::vector<Face> faces;
    for (const auto& d : raw) {
      if (d.detection_confidence < minScore) continue;
      // pyramid_up is the inverse of pyramid_down<2>; map the box back through it. (drectangle's
      // operator/ scales about the centre, which is not what is needed here.)
      dlib::drectangle r(d.rect);
      dlib::pyramid_down<2> pyr;
      for (int i = 0; i < upsample; ++i) r = pyr.rect_down(r);
      const dlib::rectangle box(
          static_cast<long>(std::lround(r.left())), static_cast<long>(std::lround(r.top())),
          static_cast<long>(std::lround(r.right())), static_cast<long>(std::lround(r.bottom())));
      Face f;
      f.score = d.detection_confidence;
      f.box = {static_cast<float>(box.left()), static_cast<float>(box.top()),
               static_cast<float>(box.width()), static_cast<float>(box.height())};
      const GrayView iv{&img[0][0], static_cast<int>(img.nc()), static_cast<int>(img.nr()),
                        static_cast<int>(img.width_step())};
      const auto bl = static_cast<double>(box.left()), bt = static_cast<double>(box.top()),
                 br = static_cast<double>(box.right()), bb = static_cast<double>(box.bottom());
      f.gain = m.normalise ? detail::contrastGain(iv, bl, bt, br, bb) : 1.0f;
      m.fitter->fit(iv, bl, bt, br, bb, 0.0f, f.points, f.gain);
      if (toOriginal != nullptr) {
        // Points and box back into the unrotated image.
        float x0 = 1e30f, y0 = 1e30f, x1 = -1e30f, y1 = -1e30f;
        for (auto& p : f.points) {
          const dlib::dpoint q = (*toOriginal)(dlib::dpoint(p.x, p.y));
          p = {static_cast<float>(q.x()), static_cast<float>(q.y())};
        }
        for (const dlib::dpoint c :
             {box.tl_corner(), box.tr_corner(), box.bl_corner(), box.br_corner()}) {
          const dlib::dpoint q = (*toOriginal)(c);
          x0 = std::min(x0, static_cast<float>(q.x()));
          y0 = std::min(y0, static_cast<float>(q.y()));
          x1 = std::max(x1, static_cast<float>(q.x()));
          y1 = std::max(y1, static_cast<float>(q.y()));
        }
        f.box = {x0, y0, x1 - x0, y1 - y0};
      }
      f.rollDeg = rollDeg;
      faces.push_back(f);
    }
    return faces;
  };
  std::vector<Face> faces = run(m.image, 0.0f, nullptr);
  // dlib's HOG detector is trained on upright faces (about +-15 deg of roll): when nothing is
  // found, retry on the image rotated by +-kRollStepDeg, +-2 kRollStepDeg, ... up to maxRollDeg.
  constexpr float kRollStepDeg = 20.0f;
  for (float a = kRollStepDeg; faces.empty() && a <= maxRollDeg + 1e-3f; a += kRollStepDeg) {
    for (const float sign : {1.0f, -1.0f}) {
      // The whole image as one rotated chip (scale 1, square of its diagonal), as fit() does.
      const float roll = sign * a;
      const double diag =
          std::ceil(std::hypot(static_cast<double>(v.width), static_cast<double>(v.height)));
      const dlib::chip_details chip(
          dlib::centered_drect(dlib::dpoint(0.5 * (v.width - 1), 0.5 * (v.height - 1)), diag, diag),
          dlib::chip_dims(static_cast<unsigned long>(diag), static_cast<unsigned long>(diag)),
          static_cast<double>(roll) * dlib::pi / 180.0);
      dlib::array2d<unsigned char> rotated;
      dlib::extract_image_chip(m.image, chip, rotated);
      const dlib::point_transform_affine toOriginal = dlib::inv(dlib::get_mapping_to_chip(chip));
      faces = run(rotated, roll, &toOriginal);
      if (!faces.empty()) break;
    }
  }
  // The shape predictor is only reliable on upright faces: where the eye line says the face is
  // rolled by more than 8 deg, fit again on an upright chip.
  for (Face& f : faces) {
    const float roll = eyeLineRollDeg(f);
    if (std::abs(roll) > 8.0f) {
      const double score = f.score;
      const Box box = f.box;
      f = fit(v, box, roll);
      f.score = score;
    }
  }
  std::sort(faces.begin(), faces.end(),
            [](const Face& a, const Face& b) { return a.score > b.score; });
  return faces;
}

float eyeLineRollDeg(const Face& f) noexcept {
  const Point& l = f.points[36];
  const Point& r = f.points[45];
  return static_cast<float>(std::atan2(r.y - l.y, r.x - l.x) * 180.0 / dlib::pi);
}

Face Detector::fit(const GrayView& v, const Box& b, float rollDeg) noexcept {
  // The box as dlib's rectangle (integer corners, right/bottom inclusive), as dlib's own use.
  const auto l = static_cast<double>(static_cast<long>(b.x)),
             t = static_cast<double>(static_cast<long>(b.y));
  const auto r = static_cast<double>(static_cast<long>(b.x + b.width)),
             bo = static_cast<double>(static_cast<long>(b.y + b.height));
  Face f;
  f.box = b;
  f.rollDeg = rollDeg;
  f.gain = m_impl->normalise ? detail::contrastGain(v, l, t, r, bo) : 1.0f;
  m_impl->fitter->fit(v, l, t, r, bo, rollDeg, f.points, f.gain);
  return f;
}

void Detector::setNormalisation(bool on) noexcept {
  m_impl->normalise = on;
  if (m_impl->blaze) m_impl->blaze->setNormalisation(on);
}

bool Detector::normalisation() const noexcept {
  return m_impl->normalise;
}

Face Detector::fitDlib(const GrayView& v, const Box& b) {
  Impl& m = *m_impl;
  if (!m.reference) {
    m.reference = std::make_unique<dlib::shape_predictor>();
    dlib::deserialize(m.modelPath) >> *m.reference;
  }
  m.load(v);
  const dlib::rectangle box(static_cast<long>(b.x), static_cast<long>(b.y),
                            static_cast<long>(b.x + b.width), static_cast<long>(b.y + b.height));
  return m.toFace((*m.reference)(m.image, box), 0.0);
}

core::Expected<GrayImage> loadGray(const std::string& path) {
  dlib::array2d<unsigned char> img;
  try {
    dlib::load_image(img, path);
  } catch (const std::exception& e) {
    return makeError(path + ": cannot read the image: " + e.what());
  }
  GrayImage g;
  g.width = static_cast<int>(img.nc());
  g.height = static_cast<int>(img.nr());
  g.pixels.resize(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height));
  for (int y = 0; y < g.height; ++y) {
    std::memcpy(&g.pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(g.width)],
                &img[y][0], static_cast<std::size_t>(g.width));
  }
  return g;
}

core::Expected<RgbImage> loadRgb(const std::string& path) {
  dlib::array2d<dlib::rgb_pixel> img;
  try {
    dlib::load_image(img, path);
  } catch (const std::exception& e) {
    return makeError(path + ": cannot read the image: " + e.what());
  }
  RgbImage out;
  out.width = static_cast<int>(img.nc());
  out.height = static_cast<int>(img.nr());
  out.pixels.resize(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height) * 3);
  std::size_t k = 0;
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      const dlib::rgb_pixel& p = img[y][x];
      out.pixels[k++] = p.red;
      out.pixels[k++] = p.green;
      out.pixels[k++] = p.blue;
    }
  }
  return out;
}

}  // namespace nasion::landmarks
