#include "BlazeFace.hpp"

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace nasion::landmarks {
std::string defaultBlazeFaceModel() {
  return NASION_LANDMARKS_MODEL_DIR "/face_detection_front_128x128_barracuda.onnx";
}
}  // namespace nasion::landmarks

namespace nasion::landmarks::detail {

namespace {
constexpr int kSize = 128;  // the front model's input: 1x128x128x3 (NHWC), RGB in [0, 1]
}

struct BlazeFace::Impl {
  cv::dnn::Net net;
  std::vector<std::string> outputs{"Identity:0", "Identity_1:0", "Identity_2:0", "Identity_3:0"};
  cv::Mat small, rgb, input, equalised;
  cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(2.0, cv::Size(8, 8));
  std::vector<cv::Mat> out;

  // The best anchor in one square of the image (x0, y0, side), in image pixels.
  bool square(const cv::Mat& gray, int x0, int y0, int side, BlazeHit& best) {
    cv::resize(gray(cv::Rect(x0, y0, side, side)), small, cv::Size(kSize, kSize), 0, 0,
               cv::INTER_AREA);
    cv::cvtColor(small, rgb, cv::COLOR_GRAY2RGB);
    rgb.convertTo(input, CV_32FC3, 1.0 / 255.0);
    const int dims[] = {1, kSize, kSize, 3};
    net.setInput(cv::Mat(4, dims, CV_32F, input.data));
    net.forward(out, outputs);
    // Scores: Identity (16x16 cells x 2 anchors), Identity_1 (8x8 x 6); boxes: Identity_2 and
    // Identity_3, 16 values per anchor: centre offset, size, 6 key points (x, y), in input pixels
    // relative to the anchor at the cell centre (the npm package's Postprocess1 kernels).
    bool found = false;
    const double s = static_cast<double>(side) / kSize;
    for (int layer = 0; layer < 2; ++layer) {
      const int cells = layer == 0 ? 16 : 8, anchors = layer == 0 ? 2 : 6;
      const float* scores = out[static_cast<std::size_t>(layer)].ptr<float>();
      const float* boxes = out[static_cast<std::size_t>(layer) + 2].ptr<float>();
      for (int cy = 0; cy < cells; ++cy) {
        for (int cx = 0; cx < cells; ++cx) {
          for (int a = 0; a < anchors; ++a) {
            const int i = (cy * cells + cx) * anchors + a;
            const float score = 1.0f / (1.0f + std::exp(-scores[i]));
            if (score <= best.score) continue;
            const float* b = boxes + static_cast<std::ptrdiff_t>(16) * i;
            const double ax = (cx + 0.5) * kSize / cells, ay = (cy + 0.5) * kSize / cells;
            best.score = score;
            best.cx = static_cast<float>(x0 + (ax + b[0]) * s);
            best.cy = static_cast<float>(y0 + (ay + b[1]) * s);
            best.width = static_cast<float>(b[2] * s);
            best.rightEye[0] = static_cast<float>(x0 + (ax + b[4]) * s);
            best.rightEye[1] = static_cast<float>(y0 + (ay + b[5]) * s);
            best.leftEye[0] = static_cast<float>(x0 + (ax + b[6]) * s);
            best.leftEye[1] = static_cast<float>(y0 + (ay + b[7]) * s);
            found = true;
          }
        }
      }
    }
    return found;
  }
};

BlazeFace::BlazeFace(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
BlazeFace::~BlazeFace() = default;

core::Expected<std::unique_ptr<BlazeFace>> BlazeFace::load(const std::string& onnxPath) {
  // OpenCV would otherwise start its own worker pool: nasion's threads are firmware's table only
  // (and the pool's threads allocated long after start-up, breaking the steady state's
  // zero-allocation rule). Detection runs sequentially on the calling thread.
  cv::setNumThreads(0);
  auto impl = std::make_unique<Impl>();
  try {
    impl->net = cv::dnn::readNetFromONNX(onnxPath);
  } catch (const cv::Exception& e) {
    return core::makeError(onnxPath + ": cannot load the BlazeFace model: " + e.what());
  }
  if (impl->net.empty()) return core::makeError(onnxPath + ": cannot load the BlazeFace model");
  impl->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return std::unique_ptr<BlazeFace>(new BlazeFace(std::move(impl)));
}

namespace {
// The origins of squares of `side` covering [0, length) with the given step (the last one flush
// with the end).
template <class F>
void coverings(int length, int side, int step, F&& f) {
  for (int a = 0;; a += step) {
    if (a + side >= length) {
      f(std::max(0, length - side));
      return;
    }
    f(a);
  }
}
}  // namespace

bool BlazeFace::detect(const GrayView& v, float minScore, BlazeHit& out) {
  if (v.data == nullptr || v.width < 32 || v.height < 32) return false;
  const cv::Mat raw(v.height, v.width, CV_8U, const_cast<std::uint8_t*>(v.data),
                    static_cast<std::size_t>(v.stride));
  BlazeHit best;
  best.score = minScore;
  // Squares of `side` over the image, `step` apart (the last one flush with the far edge).
  const auto search = [&](const cv::Mat& gray, int side, int step) {
    bool found = false;
    coverings(v.height, side, step, [&](int y0) {
      coverings(v.width, side, step,
                [&](int x0) { found = m_impl->square(gray, x0, y0, side, best) || found; });
    });
    return found;
  };
  // The short side's square at both ends of the long side (one square for a square image).
  const int side = std::min(v.width, v.height);
  const int ends = std::max({1, v.width - side, v.height - side});
  bool found = search(raw, side, ends);
  if (!found && m_normalise) {
    m_impl->clahe->apply(raw, m_impl->equalised);
    found = search(m_impl->equalised, side, ends);
    // Squares of half the side, overlapping by a third.
    if (!found && side / 2 >= 64) found = search(m_impl->equalised, side / 2, side / 3);
  }
  if (found) out = best;
  return found;
}

}  // namespace nasion::landmarks::detail
