// nasion inspect FILE [--json]: describes a device calibration (calibration.json) in every mode.
// Recordings (.mkv) arrive with issue 3. JSON keys are stable; see firmware/cli/README.md.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "Commands.hpp"
#include "nasion/tracking/core/Calibration.hpp"

namespace nasion::cli {

namespace {

using nlohmann::json;
using namespace nasion::core;  // NOLINT(google-build-using-namespace)

constexpr int kGridStepPx = 8;

// Unprojects a grid over the whole image at 1 m and projects it back.
json modeJson(const char* mode, const Intrinsics& K) {
  long valid = 0, total = 0;
  double maxErr = 0.0;
  for (int v = 0; v < K.height; v += kGridStepPx) {
    for (int u = 0; u < K.width; u += kGridStepPx) {
      ++total;
      Vec3 p;
      Vec2 back;
      if (!unproject(K, Vec2(u, v), 1000.0, p) || !project(K, p, back)) continue;
      ++valid;
      maxErr = std::max(maxErr, (back - Vec2(u, v)).norm());
    }
  }
  return {{"mode", mode},
          {"width", K.width},
          {"height", K.height},
          {"fx", K.fx},
          {"fy", K.fy},
          {"cx", K.cx},
          {"cy", K.cy},
          {"k", {K.k1, K.k2, K.k3, K.k4, K.k5, K.k6}},
          {"p1", K.p1},
          {"p2", K.p2},
          {"metric_radius", K.metricRadius},
          {"valid_fraction", static_cast<double>(valid) / static_cast<double>(total)},
          {"roundtrip_max_px", maxErr}};
}

json poseJson(const Se3& T) {
  const Quat& q = T.rotation();
  const Vec3& t = T.translation();
  return {{"q_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"t_mm", {t.x(), t.y(), t.z()}}};
}

void printText(const json& doc) {
  std::printf("%s: Azure Kinect calibration, serial %s\n", doc["file"].get<std::string>().c_str(),
              doc["serial"].get<std::string>().c_str());
  const auto& t = doc["color_T_depth"]["t_mm"];
  std::printf("color_T_depth: t = [%.3f %.3f %.3f] mm, rotation %.3f deg\n", t[0].get<double>(),
              t[1].get<double>(), t[2].get<double>(), doc["color_T_depth_angle_deg"].get<double>());
  std::printf("%-6s %-15s %5s %5s %10s %10s %10s %10s %7s %8s %12s\n", "camera", "mode", "w", "h",
              "fx", "fy", "cx", "cy", "radius", "valid%", "roundtrip px");
  for (const char* cam : {"depth", "color"}) {
    for (const auto& m : doc[cam]) {
      std::printf("%-6s %-15s %5d %5d %10.4f %10.4f %10.4f %10.4f %7.3f %8.2f %12.2e\n", cam,
                  m["mode"].get<std::string>().c_str(), m["width"].get<int>(),
                  m["height"].get<int>(), m["fx"].get<double>(), m["fy"].get<double>(),
                  m["cx"].get<double>(), m["cy"].get<double>(), m["metric_radius"].get<double>(),
                  100.0 * m["valid_fraction"].get<double>(), m["roundtrip_max_px"].get<double>());
    }
  }
}

}  // namespace

int inspectMain(int argc, char** argv) {
  std::string path;
  bool asJson = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: nasion inspect FILE [--json]\n"
          "  FILE  an Azure Kinect calibration.json (the device's factory calibration)\n"
          "  Prints the serial, color_T_depth and, for every depth mode and color resolution,\n"
          "  the pixel intrinsics and an unproject->project round-trip check over the image.\n");
      return 0;
    }
    if (a == "--json") {
      asJson = true;
    } else if (path.empty() && !a.starts_with("-")) {
      path = a;
    } else {
      std::fprintf(stderr, "nasion inspect: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (path.empty()) {
    std::fprintf(stderr, "usage: nasion inspect FILE [--json]\n");
    return 2;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "nasion inspect: %s: cannot open\n", path.c_str());
    return 1;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  const auto cal = parseK4aCalibration(ss.str(), path);
  if (!cal.ok()) {
    std::fprintf(stderr, "nasion inspect: %s\n", cal.error().message.c_str());
    return 1;
  }

  json doc = {
      {"file", path},
      {"kind", "calibration"},
      {"serial", cal->serial},
      {"color_T_depth", poseJson(cal->color_T_depth())},
      {"color_T_depth_angle_deg", logSo3(cal->color_T_depth().rotation()).norm() * 180.0 / M_PI},
      {"depth", json::array()},
      {"color", json::array()}};
  for (DepthMode m : kAllDepthModes) {
    const auto K = depthModeIntrinsics(cal->depth, m);
    if (!K.ok()) {
      std::fprintf(stderr, "nasion inspect: %s: %s\n", path.c_str(), K.error().message.c_str());
      return 1;
    }
    doc["depth"].push_back(modeJson(toString(m), *K));
  }
  for (ColorResolution r : kAllColorResolutions) {
    const auto K = colorModeIntrinsics(cal->color, r);
    if (!K.ok()) {
      std::fprintf(stderr, "nasion inspect: %s: %s\n", path.c_str(), K.error().message.c_str());
      return 1;
    }
    doc["color"].push_back(modeJson(toString(r), *K));
  }
  if (asJson) {
    std::printf("%s\n", doc.dump(2).c_str());
  } else {
    printText(doc);
  }
  return 0;
}

}  // namespace nasion::cli
