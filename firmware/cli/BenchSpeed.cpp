// nasion bench speed: where a capture pair's time goes, on one core, over subject 0's cached
// 1080p protocol session: ROI decode, face detection (acquisition frames), the landmark fits,
// triangulation + alignment (the stereo method's), the ICP (the depth-phm method's solve) and the
// fused solve. Median and p99 per pair. The side-by-side with Open3D's ICP is a separate binary
// (tests/bench/bench_icp, built when Open3D is installed: toolchain/run.sh bench).
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "TrackSession.hpp"

namespace nasion::cli {

namespace {

struct Figure {
  std::vector<double> ms;
  double pct(double p) const {
    if (ms.empty()) return 0;
    std::vector<double> v = ms;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
  }
};

}  // namespace

int benchSpeed(double durationS, const std::string& dir) {
  std::string session;
  {
    auto det = landmarks::Detector::create();
    if (!det.ok()) {
      std::fprintf(stderr, "nasion bench speed: %s\n", det.error().message.c_str());
      return 1;
    }
    auto s = protocolSession(dir, 0, durationS, *det.value());
    if (!s.ok()) {
      std::fprintf(stderr, "nasion bench speed: %s\n", s.error().message.c_str());
      return 1;
    }
    session = *s;
  }
  Figure decode, detect, landmarks, triangulate, icp, fuse, fusedTotal;
  for (const track::Method m :
       {track::Method::Fused, track::Method::Stereo, track::Method::DepthPhm}) {
    TrackSessionOptions o;
    o.sessionDir = session;
    o.config.method = m;
    o.onFrame = [&](const track::TrackResult& r, double decodeMs) {
      if (r.times.detectMs > 0) detect.ms.push_back(r.times.detectMs);
      if (m == track::Method::Fused) {
        decode.ms.push_back(decodeMs);
        if (r.times.landmarksMs > 0) landmarks.ms.push_back(r.times.landmarksMs);
        if (r.outcome == track::Outcome::Tracked) fuse.ms.push_back(r.times.solveMs);
        fusedTotal.ms.push_back(decodeMs + r.times.detectMs + r.times.landmarksMs + r.times.initMs +
                                r.times.solveMs);
      } else if (m == track::Method::Stereo) {
        triangulate.ms.push_back(r.times.initMs);
      } else if (r.outcome == track::Outcome::Tracked) {
        icp.ms.push_back(r.times.solveMs);
      }
    };
    std::string csv;
    std::fprintf(stderr, "nasion bench speed: %s on %s\n", track::toString(m), session.c_str());
    if (auto s = trackSession(o, csv, nullptr); !s.ok()) {
      std::fprintf(stderr, "nasion bench speed: %s\n", s.error().message.c_str());
      return 1;
    }
  }
  std::printf(
      "nasion bench speed: per capture pair, one core, 1080p MJPEG + NFOV depth, %.0f s "
      "protocol (%zu pairs)\n  %-46s %9s %9s %7s\n",
      durationS, decode.ms.size(), "stage", "p50 ms", "p99 ms", "frames");
  const auto row = [](const char* name, const Figure& f) {
    std::printf("  %-46s %9.2f %9.2f %7zu\n", name, f.pct(0.5), f.pct(0.99), f.ms.size());
  };
  row("decode (ROI, both color images)", decode);
  row("detect (HOG, acquisition frames only)", detect);
  row("landmarks (68-point fits, both cameras)", landmarks);
  row("triangulate + align (stereo method)", triangulate);
  row("ICP, point-to-plane (depth-phm method)", icp);
  row("fuse (fused Gauss-Newton, 7 parameters)", fuse);
  row("fused total: decode + landmarks + fuse", fusedTotal);
  std::printf("  target: fused total <= 10 ms median, <= 20 ms p99\n");
  return 0;
}

}  // namespace nasion::cli
