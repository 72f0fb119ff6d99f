// nasion bench core | jpeg | playback: benchmarks. Print figures; never assert on time.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "BenchSupport.hpp"
#include "Commands.hpp"
#include "nasion/tracking/core/Calibration.hpp"

namespace nasion::cli {

namespace {

using namespace nasion::core;  // NOLINT(google-build-using-namespace)
using Clock = std::chrono::steady_clock;

// A retail-like calibration: used so the benchmark needs no file.
Intrinsics nfovDepth() {
  Intrinsics K;
  K.cx = 0.5031 * 1024 - 192 - 0.5;
  K.cy = 0.5102 * 1024 - 180 - 0.5;
  K.fx = 0.4925 * 1024;
  K.fy = 0.4927 * 1024;
  K.k1 = 0.5412, K.k2 = -0.0198, K.k3 = -0.0027, K.k4 = 0.8851, K.k5 = 0.0843, K.k6 = -0.0135;
  K.p2 = -7.1e-5, K.p1 = 2.1e-5;
  K.metricRadius = 1.74;
  K.width = 640, K.height = 576;
  return K;
}

Intrinsics color1080p() {
  Intrinsics K;
  K.cx = 0.4997 * 1920 - 0.5;
  K.cy = 0.5071 * 1440 - 180 - 0.5;
  K.fx = 0.4781 * 1920;
  K.fy = 0.6375 * 1440;
  K.k1 = 0.3264, K.k2 = -2.4812, K.k3 = 1.4495, K.k4 = 0.2061, K.k5 = -2.2961, K.k6 = 1.3712;
  K.p2 = -1.31e-4, K.p1 = -1.58e-4;
  K.width = 1920, K.height = 1080;
  return K;
}

template <class F>
double nsPerCall(long n, F&& f) {
  const auto t0 = Clock::now();
  for (long i = 0; i < n; ++i) f(i);
  const auto t1 = Clock::now();
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(n);
}

volatile double g_sink;  // keeps results alive

}  // namespace

int benchMain(int argc, char** argv) {
  long n = 0;
  std::string what;
  std::string dir = "/tmp";
  int subjects = 10;
  double durationS = 0;  // 0: the benchmark's own default
  bool reuse = false;
  bool discard = false;
  int from = 0;
  std::string config = NASION_SOURCE_DIR "/board/loopback/cyclonedds.xml";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: nasion bench core|jpeg|playback|dds [--iterations N] [--dir DIR] [--config XML]\n"
          "  core      camera model and SE(3) operations of tracking/core (ns per call)\n"
          "  jpeg      MJPEG decode, full / DCT-scaled / 512x512 ROI, 2160p and 720p frames\n"
          "  playback  captures/s reading a 2160p MJPEG + NFOV depth recording (written to DIR)\n"
          "  dds       HeadPose latency p50/p99 and highest rate between two processes on "
          "loopback\n"
          "            (Cyclone profile --config, default board/loopback/cyclonedds.xml)\n"
          "  synth     synthetic session generation: capture pairs/s at 720p, 1080p, 2160p\n"
          "            (render, sensor model, MJPEG encode, Matroska write; one core)\n"
          "  accuracy  every method on --subjects N (10) protocol sessions of --duration-s T (61)\n"
          "            cached in --dir, exact and perturbed PHM: the study's Table II, JSON and a\n"
          "            per-DoF plot (--reuse: evaluate the poses already tracked in --dir;\n"
          "            --from K: only subjects K.., to share the work between processes;\n"
          "            --discard-recordings: delete a subject's .mkv files once it is tracked)\n"
          "  pipeline  the appliance on a cached 1080p protocol session of --duration-s T (24):\n"
          "            paced (latency p50/p99, drops, CPU) and as fast as possible (pairs/s)\n"
          "  speed     per-stage time per capture pair on one core (decode, detect, landmarks,\n"
          "            triangulate, ICP, fuse) on the same cached session\n");
      return 0;
    }
    if (a == "--iterations" && i + 1 < argc) {
      n = std::strtol(argv[++i], nullptr, 10);
      if (n <= 0) {
        std::fprintf(stderr, "nasion bench: --iterations must be > 0\n");
        return 2;
      }
    } else if (a == "--from" && i + 1 < argc) {
      from = std::max(0, std::atoi(argv[++i]));
    } else if (a == "--reuse") {
      reuse = true;
    } else if (a == "--discard-recordings") {
      discard = true;
    } else if (a == "--subjects" && i + 1 < argc) {
      subjects = std::atoi(argv[++i]);
    } else if (a == "--duration-s" && i + 1 < argc) {
      durationS = std::atof(argv[++i]);
    } else if (a == "--dir" && i + 1 < argc) {
      dir = argv[++i];
    } else if (a == "--config" && i + 1 < argc) {
      config = argv[++i];
    } else if (what.empty() &&
               (a == "core" || a == "jpeg" || a == "playback" || a == "dds" || a == "synth" ||
                a == "accuracy" || a == "pipeline" || a == "speed")) {
      what = a;
    } else {
      std::fprintf(stderr, "nasion bench: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (what.empty()) {
    std::fprintf(stderr, "usage: nasion bench core|jpeg|playback [--iterations N]\n");
    return 2;
  }
  if (what == "jpeg") return benchJpeg(n > 0 ? n : 20);
  if (what == "playback") return benchPlayback(n > 0 ? n : 300, dir);
  if (what == "dds") return benchDds(n > 0 ? n : 2000, config);
  if (what == "synth") return benchSynth(n > 0 ? n : 60, dir);
  if (what == "speed")
    return benchSpeed(durationS > 0 ? durationS : 24.0, dir == "/tmp" ? "/tmp/nasion-bench" : dir);
  if (what == "pipeline")
    return benchPipeline(durationS > 0 ? durationS : 24.0,
                         dir == "/tmp" ? "/tmp/nasion-bench" : dir);
  if (what == "accuracy")
    return benchAccuracy(subjects, durationS > 0 ? durationS : 61.0,
                         dir == "/tmp" ? "/tmp/nasion-bench" : dir, reuse, from, discard);
  return benchCore(n > 0 ? n : 200000);
}

int benchCore(long n) {
  const Intrinsics D = nfovDepth();
  const Intrinsics C = color1080p();
  std::vector<Vec3> pts(1024);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double a = static_cast<double>(i) * 0.618;
    pts[i] = Vec3(150.0 * std::sin(a), 120.0 * std::cos(1.3 * a), 650.0 + 40.0 * std::sin(0.7 * a));
  }
  const Se3 T(expSo3(Vec3(0.1, -0.2, 0.05)), Vec3(10, -5, 700));
  const Vec6 xi = T.log();

  std::printf("nasion bench core: %ld iterations per figure, one thread\n", n);
  std::printf("%-44s %10s\n", "operation", "ns/call");
  auto row = [](const char* name, double ns) { std::printf("%-44s %10.1f\n", name, ns); };
  row("project, 1080p color (with 2x3 Jacobian)", nsPerCall(n, [&](long i) {
        Vec2 uv;
        Mat23 J;
        project(C, pts[static_cast<std::size_t>(i) & 1023], uv, &J);
        g_sink = uv.x() + J(0, 0);
      }));
  row("project, 1080p color", nsPerCall(n, [&](long i) {
        Vec2 uv;
        project(C, pts[static_cast<std::size_t>(i) & 1023], uv);
        g_sink = uv.x();
      }));
  row("unproject, NFOV depth pixel", nsPerCall(n, [&](long i) {
        Vec3 p;
        unproject(D, Vec2(static_cast<double>(i % 640), static_cast<double>((i / 640) % 576)),
                  700.0, p);
        g_sink = p.x();
      }));
  row("Se3::exp", nsPerCall(n, [&](long i) {
        g_sink = Se3::exp(xi * (1.0 + 1e-9 * static_cast<double>(i))).translation().x();
      }));
  row("Se3::log", nsPerCall(n, [&](long) { g_sink = T.log()(0); }));
  row("Se3 compose", nsPerCall(n, [&](long) { g_sink = (T * T).translation().x(); }));
  row("Se3::act (with 3x6 Jacobian)", nsPerCall(n, [&](long i) {
        Mat36 J;
        g_sink = T.act(pts[static_cast<std::size_t>(i) & 1023], &J).x() + J(0, 5);
      }));
  // A whole NFOV depth image to a point cloud by per-pixel unprojection (the tracker will use a
  // precomputed unprojection table instead; this is the cost of building it once).
  const long reps = std::max(1L, n / 100000);
  const double tableNs = nsPerCall(reps, [&](long) {
    double s = 0;
    for (int v = 0; v < D.height; ++v) {
      for (int u = 0; u < D.width; ++u) {
        Vec3 p;
        if (unproject(D, Vec2(u, v), 1.0, p)) s += p.x();
      }
    }
    g_sink = s;
  });
  std::printf("%-44s %10.2f ms\n", "unprojection table, NFOV 640x576", tableNs / 1e6);
  return 0;
}

}  // namespace nasion::cli
