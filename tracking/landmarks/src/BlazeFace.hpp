// MediaPipe BlazeFace (the 128x128 front model, models/README.md) through OpenCV DNN: the fast
// face detector that acquires the face (tests/bench/bench_detect: 100 % of the frames dlib's HOG
// finds, 5.7x faster). OpenCV's headers stay in src/BlazeFace.cpp.
#pragma once

#include <memory>
#include <string>

#include "nasion/tracking/core/Expected.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"

namespace nasion::landmarks::detail {

struct BlazeHit {
  float cx = 0, cy = 0, width = 0;  // box centre and width, pixels of the searched image
  float score = 0;                  // sigmoid of the best anchor
  float rightEye[2] = {0, 0};       // the subject's right eye (image left), pixels
  float leftEye[2] = {0, 0};
};

class BlazeFace {
 public:
  static core::Expected<std::unique_ptr<BlazeFace>> load(const std::string& onnxPath);
  ~BlazeFace();
  // The best face in a gray image, searched in the overlapping squares that cover it (one for a
  // square image, two for 16:9). When none holds a face scoring minScore: with normalisation,
  // again on the image equalised by CLAHE (dim or flat light), then in squares of half the side
  // (a small, far face: the front model finds faces down to about a sixth of its input, 20 px of
  // 128). False when nothing scores minScore.
  bool detect(const GrayView& image, float minScore, BlazeHit& out);
  void setNormalisation(bool on) noexcept { m_normalise = on; }

  struct Impl;

 private:
  explicit BlazeFace(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
  bool m_normalise = true;
};

}  // namespace nasion::landmarks::detail
