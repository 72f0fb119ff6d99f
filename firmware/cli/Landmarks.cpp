// nasion landmarks IMAGE... [--json] [--detector D]: the faces' boxes and their 68 points, per
// image. JSON keys are stable: firmware/cli/README.md.
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "Commands.hpp"
#include "nasion/tracking/landmarks/Landmarks.hpp"

namespace nasion::cli {

namespace {

// A file name as a JSON string's content.
std::string jsonEscaped(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out;
}

struct LandmarksArgs {
  std::vector<std::string> images;
  bool json = false;
  std::string model = landmarks::kDefaultModel;
  int upsample = 0;
  std::string detector = "blazeface";
};

int runLandmarks(const LandmarksArgs& a) {
  const std::vector<std::string>& images = a.images;
  const bool json = a.json;
  const int upsample = a.upsample;
  auto det = landmarks::Detector::create(
      a.model, a.detector == "blazeface" ? landmarks::defaultBlazeFaceModel() : std::string());
  if (!det.ok()) {
    std::fprintf(stderr, "nasion landmarks: %s\n", det.error().message.c_str());
    return 1;
  }
  int rc = 0;
  if (json) std::printf("{\"images\":[");
  for (std::size_t k = 0; k < images.size(); ++k) {
    const auto img = landmarks::loadGray(images[k]);
    if (!img.ok()) {
      std::fprintf(stderr, "nasion landmarks: %s\n", img.error().message.c_str());
      rc = 1;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto faces = (*det)->detectEvery(img->view(), upsample);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (json) {
      std::printf("%s{\"file\":\"%s\",\"width\":%d,\"height\":%d,\"detect_ms\":%.2f,\"faces\":[",
                  k ? "," : "", jsonEscaped(images[k]).c_str(), img->width, img->height, ms);
      for (std::size_t f = 0; f < faces.size(); ++f) {
        const auto& b = faces[f].box;
        std::printf(
            "%s{\"box\":{\"x\":%.1f,\"y\":%.1f,\"width\":%.1f,\"height\":%.1f},\"score\":%.4f,"
            "\"points\":[",
            f ? "," : "", b.x, b.y, b.width, b.height, faces[f].score);
        for (std::size_t i = 0; i < landmarks::kPointCount; ++i) {
          std::printf("%s[%.1f,%.1f]", i ? "," : "", faces[f].points[i].x, faces[f].points[i].y);
        }
        std::printf("]}");
      }
      std::printf("]}");
    } else {
      std::printf("%s: %dx%d, %zu face(s), %.1f ms\n", images[k].c_str(), img->width, img->height,
                  faces.size(), ms);
      for (const auto& f : faces) {
        std::printf("  box %.0f,%.0f %.0fx%.0f score %.2f; nose tip %.1f,%.1f\n", f.box.x, f.box.y,
                    f.box.width, f.box.height, f.score, f.points[30].x, f.points[30].y);
      }
    }
  }
  if (json) std::printf("]}\n");
  return rc;
}

}  // namespace

Run addLandmarks(CLI::App& cmd) {
  auto a = std::make_shared<LandmarksArgs>();
  cmd.footer(
      "Detects faces and their 68 Multi-PIE landmarks (dlib shape predictor) in PNG or JPEG\n"
      "images. The default detector is the box's: BlazeFace's face first (again on a\n"
      "contrast-equalised image when it finds nothing: dark photographs), then dlib HOG's other\n"
      "faces; --detector hog: dlib's HOG alone. Points are pixels, 0-based, (0,0) = centre of\n"
      "the top-left pixel.\n"
      "Exit 1 when an image cannot be read (the others are still processed).");
  cmd.add_option("IMAGE", a->images, "PNG or JPEG images")->required();
  cmd.add_flag("--json", a->json, "one JSON document (keys: firmware/cli/README.md)");
  cmd.add_option("--upsample", a->upsample,
                 "double the image N times first, to find faces smaller than ~80 px")
      ->type_name("N")
      ->check(within(0, 8));
  cmd.add_option("--model", a->model, "the shape predictor")->type_name("FILE");
  cmd.add_option("--detector", a->detector,
                 "blazeface (the box's BlazeFace first, then dlib HOG's other faces) or hog")
      ->type_name("D")
      ->check(CLI::IsMember({"blazeface", "hog"}));
  return [a] { return runLandmarks(*a); };
}

}  // namespace nasion::cli
