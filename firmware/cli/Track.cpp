// nasion track SESSION_DIR [--method M] [--phm FILE] --out POSES.csv: tracks a recorded session
// offline (capture pairs in device-time order) and writes one Pose CSV row per pair.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "Commands.hpp"
#include "TrackSession.hpp"

namespace nasion::cli {

int trackMain(int argc, char** argv) {
  TrackSessionOptions o;
  std::string out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: nasion track SESSION_DIR [--method M] [--phm FILE] [--subset S] [--filter]\n"
          "                    [--detector D]\n"
          "                    --out POSES.csv\n"
          "  Tracks a recorded session (master.mkv, subordinate.mkv, rig.json, subject.phm) and\n"
          "  writes one row per capture pair: Pose CSV (t_us,seq,valid,status,tx_mm,...,qz), then\n"
          "  outcome,reason,reproj_px,icp_mm,inliers,sigma_mm,degraded,decode_ms,track_ms.\n"
          "  --method  fused (default) | stereo | stereo-phm | mono | mono-phm | depth-phm | "
          "marle\n"
          "  --phm     head model (default SESSION_DIR/subject.phm)\n"
          "  --subset  landmarks: eyes-nose | eyes-nose-brows | eyes-nose-brows-mouth (default) | "
          "all\n"
          "  --landmark-sigma-px S  the landmarks' noise in the fused solve (default 3)\n"
          "  --filter  smooth the poses (constant-velocity Kalman filter, no added delay)\n"
          "  --detector  blazeface (default; dlib HOG when it finds nothing) | hog: acquisition\n");
      return 0;
    }
    if (a == "--method" && i + 1 < argc) {
      auto m = track::parseMethod(argv[++i]);
      if (!m.ok()) {
        std::fprintf(stderr, "nasion track: %s\n", m.error().message.c_str());
        return 2;
      }
      o.config.method = m.value();
    } else if (a == "--phm" && i + 1 < argc) {
      o.phmPath = argv[++i];
    } else if (a == "--subset" && i + 1 < argc) {
      const std::string s = argv[++i];
      if (!landmarks::parseSubset(s, o.config.subset)) {
        std::fprintf(stderr, "nasion track: --subset: unknown subset '%s'\n", s.c_str());
        return 2;
      }
    } else if (a == "--detector" && i + 1 < argc) {
      const std::string d = argv[++i];
      if (d != "hog" && d != "blazeface") {
        std::fprintf(stderr, "nasion track: --detector: expected hog or blazeface, got '%s'\n",
                     d.c_str());
        return 2;
      }
      o.blazeFace = d == "blazeface";
    } else if (a == "--landmark-sigma-px" && i + 1 < argc) {
      o.config.landmarkSigmaPx = std::atof(argv[++i]);
      if (!(o.config.landmarkSigmaPx > 0.1 && o.config.landmarkSigmaPx < 50)) {
        std::fprintf(stderr, "nasion track: --landmark-sigma-px: expected 0.1..50\n");
        return 2;
      }
    } else if (a == "--filter") {
      o.config.filter.enabled = true;
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "nasion track: unknown option '%s'\n", a.c_str());
      return 2;
    } else {
      o.sessionDir = a;
    }
  }
  if (o.sessionDir.empty() || out.empty()) {
    std::fprintf(stderr, "usage: nasion track SESSION_DIR [--method M] --out POSES.csv\n");
    return 2;
  }
  std::string csv;
  TrackSummary summary;
  if (auto s = trackSession(o, csv, &summary); !s.ok()) {
    std::fprintf(stderr, "nasion track: %s\n", s.error().message.c_str());
    return 1;
  }
  std::ofstream f(out, std::ios::binary);
  f << csv;
  f.close();
  if (!f) {
    std::fprintf(stderr, "nasion track: %s: cannot write\n", out.c_str());
    return 1;
  }
  std::printf(
      "nasion track: %s: %llu pairs, %llu valid (%.2f %%), method %s; track %.2f ms median, %.2f "
      "ms p99; decode %.2f ms median\n",
      o.sessionDir.c_str(), static_cast<unsigned long long>(summary.pairs),
      static_cast<unsigned long long>(summary.valid),
      summary.pairs
          ? 100.0 * static_cast<double>(summary.valid) / static_cast<double>(summary.pairs)
          : 0.0,
      track::toString(o.config.method), summary.trackMsP50, summary.trackMsP99,
      summary.decodeMsP50);
  return 0;
}

}  // namespace nasion::cli
