// An allocation-free evaluator of dlib's shape predictor (Kazemi & Sullivan, "One millisecond face
// alignment with an ensemble of regression trees", CVPR 2014), over the model data of dlib's
// shape_predictor_68_face_landmarks.dat. dlib's own operator() allocates on every call (a feature
// vector, the result's parts); the tracker's per-frame fit must not. The evaluation follows
// dlib/image_processing/shape_predictor.h step by step (feature pixels placed by the similarity
// transform from the mean shape to the current shape, pixel positions rounded as dlib::point
// does, trees walked with the same comparison), so its points equal dlib's; the equivalence is
// tested. It also takes a rotated box (in-plane roll), which dlib would need an image chip for.
#pragma once

#include <cstdint>
#include <vector>

#include "nasion/tracking/landmarks/Landmarks.hpp"

namespace nasion::landmarks::detail {

struct ErtModel {
  struct Split {
    std::uint32_t idx1 = 0, idx2 = 0;
    float thresh = 0;
  };
  struct Tree {
    std::uint32_t firstSplit = 0, splitCount = 0;  // into Level::splits
    std::uint32_t firstLeaf = 0;                   // into Level::leaves, in units of a shape
  };
  struct Level {
    std::vector<std::uint32_t> anchor;  // per feature pixel: the landmark it is attached to
    std::vector<float> delta;           // per feature pixel: x, y offset in mean-shape units
    std::vector<Split> splits;
    std::vector<Tree> trees;
    std::vector<float> leaves;  // shape-sized (2 x parts) increments
  };
  std::size_t parts = 0;
  std::vector<float> initialShape;  // x0 y0 x1 y1 ... in the unit box
  std::vector<Level> levels;
  std::size_t maxFeatures = 0;
};

// The photometric normalisation of the shape predictor. Its features are differences of two
// pixels compared with thresholds learnt on well-exposed photographs (300-W), so an offset of the
// image cancels and a gain does not: a face under dim light (or low contrast) walks down the
// wrong branches. The gain that brings the contrast of the box's inner part (the standard
// deviation of a 16 x 16 sample grid over its central 70 %) up to kReferenceStd, never below 1 (a
// well-exposed face is evaluated exactly as dlib does) and at most kMaxGain (noise). A few
// hundred pixel reads: about 1 us.
inline constexpr float kReferenceStd = 38.0f;
inline constexpr float kMaxGain = 3.5f;
float contrastGain(const GrayView& image, double left, double top, double right,
                   double bottom) noexcept;

class ErtFitter {
 public:
  explicit ErtFitter(const ErtModel& model);
  // The rectangle is dlib's (left, top, right, bottom, inclusive corners). rollDeg rotates it about
  // its centre (image y down, positive = clockwise). gain multiplies every feature pixel (the
  // photometric normalisation, contrastGain(); 1: dlib's own evaluation).
  void fit(const GrayView& image, double left, double top, double right, double bottom,
           float rollDeg, std::array<Point, kPointCount>& out, float gain = 1.0f) noexcept;

 private:
  const ErtModel& m_model;
  std::vector<float> m_shape;
  std::vector<float> m_features;
};

}  // namespace nasion::landmarks::detail
