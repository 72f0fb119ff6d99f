// nasion bench core | jpeg | playback | dds | synth | accuracy | pipeline | speed | budget |
// robustness:
// benchmarks, one subcommand each with its own options. Print figures; never assert on time.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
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

namespace {

// One benchmark's options (each subcommand has its own, with its own defaults).
struct BenchArgs {
  long iterations = 0;
  std::string dir = "/tmp/nasion-bench";
  std::string config = NASION_SOURCE_DIR "/board/loopback/cyclonedds.xml";
  std::string security;  // bench dds: DDS Security's directory (box -> consumer)
  int subjects = 10, from = 0;
  double durationS = 24;
  bool reuse = false, discard = false, live = false, fusedOnly = false, calibratedRig = false;
  std::vector<std::string> phms;
  double priorWeight = 50.0;
  std::string parts;  // budget: the breakdown child's session
  bool quick = false;
  int subject = 1;
  std::string csv, only;
};

void iterationsOption(CLI::App& b, BenchArgs& a, long n) {
  a.iterations = n;
  b.add_option("--iterations", a.iterations, "repetitions per figure")
      ->type_name("N")
      ->check(positive());
}
void dirOption(CLI::App& b, BenchArgs& a, const char* dir) {
  a.dir = dir;
  b.add_option("--dir", a.dir, "where recordings are written or cached")->type_name("DIR");
}
void durationOption(CLI::App& b, BenchArgs& a, double s) {
  a.durationS = s;
  b.add_option("--duration-s", a.durationS, "protocol session length, s")
      ->type_name("T")
      ->check(positive());
}

void accuracyOptions(CLI::App& b, BenchArgs& a) {
  b.add_option("--subjects", a.subjects, "subjects 0..N-1")
      ->type_name("N")
      ->check(within(1, 10000));
  durationOption(b, a, 61);
  dirOption(b, a, "/tmp/nasion-bench");
  b.add_flag("--reuse", a.reuse, "evaluate the poses already tracked in --dir");
  b.add_option("--from", a.from, "only subjects K.., to share the work between processes")
      ->type_name("K")
      ->check(within(0, 10000));
  b.add_flag("--discard-recordings", a.discard,
             "delete a subject's .mkv files once every method has tracked it");
  b.add_flag("--fused-only", a.fusedOnly, "the fused method only (not the study's methods)");
  b.add_flag("--calibrated-rig", a.calibratedRig,
             "also track the fused rows with a rig.json calibrated from a synthetic calibration "
             "session of the same rig (cached in --dir) instead of the true one");
}

// The benchmarks as subcommands of `nasion bench`: each with its options and what runs it.
struct Benches {
  CLI::App& cmd;
  std::vector<std::pair<CLI::App*, Run>> runs;
  void operator()(const char* name, const char* what,
                  const std::function<void(CLI::App&, BenchArgs&)>& options,
                  int (*run)(const BenchArgs&)) {
    auto a = std::make_shared<BenchArgs>();
    CLI::App* b = cmd.add_subcommand(name, what);
    options(*b, *a);
    runs.emplace_back(b, [a, run] { return run(*a); });
  }
};

// One part at a time: the library calls, decode, playback, DDS, OpenIGTLink, the generator.
void addComponentBenches(Benches& bench) {
  bench(
      "core", "camera model and SE(3) operations of tracking/core (ns per call)",
      [](CLI::App& b, BenchArgs& a) { iterationsOption(b, a, 200000); },
      [](const BenchArgs& a) { return benchCore(a.iterations); });
  bench(
      "jpeg", "MJPEG decode, full / DCT-scaled / 512x512 ROI, 2160p and 720p frames",
      [](CLI::App& b, BenchArgs& a) { iterationsOption(b, a, 20); },
      [](const BenchArgs& a) { return benchJpeg(a.iterations); });
  bench(
      "playback", "captures/s reading a 2160p MJPEG + NFOV depth recording (written to DIR)",
      [](CLI::App& b, BenchArgs& a) {
        iterationsOption(b, a, 300);
        dirOption(b, a, "/tmp");
      },
      [](const BenchArgs& a) { return benchPlayback(a.iterations, a.dir); });
  bench(
      "dds", "HeadPose latency p50/p99 and highest rate between two processes on loopback",
      [](CLI::App& b, BenchArgs& a) {
        iterationsOption(b, a, 2000);
        b.add_option("--config", a.config, "the Cyclone DDS profile")->type_name("XML");
        b.add_option("--security", a.security,
                     "with DDS Security: toolchain/make-dds-security.sh's directory (the box "
                     "publishes, the consumer receives)")
            ->type_name("DIR");
      },
      [](const BenchArgs& a) { return benchDds(a.iterations, a.config, a.security); });
  bench(
      "igtl",
      "OpenIGTLink TRANSFORM latency p50/p99 from publication to two loopback clients, and "
      "the igtl thread's CPU at 30 Hz",
      [](CLI::App& b, BenchArgs& a) { iterationsOption(b, a, 300); },
      [](const BenchArgs& a) { return benchIgtl(a.iterations); });
  bench(
      "synth",
      "synthetic session generation: capture pairs/s at 720p, 1080p, 2160p (render, sensor "
      "model, MJPEG encode, Matroska write; one core)",
      [](CLI::App& b, BenchArgs& a) {
        iterationsOption(b, a, 60);
        dirOption(b, a, "/tmp");
      },
      [](const BenchArgs& a) { return benchSynth(a.iterations, a.dir); });
}

// The tracker and the box as a whole: accuracy, the pipeline, budgets, enrollment, robustness.
void addSystemBenches(Benches& bench) {
  bench("accuracy",
        "every method on --subjects protocol sessions cached in --dir, exact and perturbed PHM: "
        "the study's Table II, JSON and a per-DoF plot",
        accuracyOptions, [](const BenchArgs& a) {
          AccuracyOptions o;
          o.subjects = a.subjects;
          o.durationS = a.durationS;
          o.dir = a.dir;
          o.reuse = a.reuse;
          o.from = a.from;
          o.discardRecordings = a.discard;
          o.fusedOnly = a.fusedOnly;
          o.calibratedRig = a.calibratedRig;
          return benchAccuracy(o);
        });
  bench(
      "pipeline",
      "the appliance on a cached 1080p protocol session: paced (latency p50/p99, drops, CPU) "
      "and as fast as possible (pairs/s); --live: through libk4a (the double) instead",
      [](CLI::App& b, BenchArgs& a) {
        durationOption(b, a, 24);
        dirOption(b, a, "/tmp/nasion-bench");
        b.add_flag("--live", a.live,
                   "run a live configuration (the session's serials and modes) through libk4a "
                   "(NASION_K4A_LIBRARY; K4A_DOUBLE_DEVICES defaults to the session): cold "
                   "start and latency from each capture's arrival");
      },
      [](const BenchArgs& a) { return benchPipeline(a.durationS, a.dir, a.live); });
  bench(
      "speed",
      "per-stage time per capture pair on one core (decode, detect, landmarks, triangulate, "
      "ICP, fuse) on the same cached session",
      [](CLI::App& b, BenchArgs& a) {
        durationOption(b, a, 24);
        dirOption(b, a, "/tmp/nasion-bench");
      },
      [](const BenchArgs& a) { return benchSpeed(a.durationS, a.dir); });
  bench(
      "budget",
      "the box's budgets: `nasion run --replay` as a child on the cached 1080p session: start "
      "-> READY and -> first valid pose, RSS over the run with a breakdown, CPU per thread",
      [](CLI::App& b, BenchArgs& a) {
        durationOption(b, a, 24);
        dirOption(b, a, "/tmp/nasion-bench");
        // The breakdown runs in a fresh process: this one, with --parts.
        b.add_option("--parts", a.parts, "(internal) measure the parts of BOOT on SESSION")
            ->type_name("SESSION")
            ->group("");
      },
      [](const BenchArgs& a) {
        return a.parts.empty() ? benchBudget(a.durationS, a.dir) : benchBudgetParts(a.parts);
      });
  bench(
      "enroll-fit",
      "the MakeHuman fit and PHM annotation (tracking/enroll) on the true face of synthetic "
      "subjects' PHMs: face RMS, landmarks, 10-20 against the truth",
      [](CLI::App& b, BenchArgs& a) {
        b.add_option("PHM", a.phms, "true head models (a synthetic session's subject.phm)")
            ->required()
            ->type_name("TRUE.phm...");
        b.add_option("--out-dir", a.dir, "write each enrolled PHM here")->type_name("DIR");
        a.dir.clear();
        b.add_option("--prior-weight", a.priorWeight,
                     "the weights' prior (lambda of lambda |w|^2 against mm^2 of residual)")
            ->type_name("L")
            ->check(positive());
      },
      [](const BenchArgs& a) { return benchEnrollFit(a.phms, a.dir, a.priorWeight); });
  bench(
      "robustness",
      "the fused tracker over exposure, blur, distance, resolution, occlusions and drops, and "
      "the harsh case: valid %, landmark-backed %, first pose, re-acquisition, RMSD, target "
      "error (minutes; --quick: a reduced sweep)",
      [](CLI::App& b, BenchArgs& a) {
        durationOption(b, a, 6);
        dirOption(b, a, "/tmp/nasion-bench");
        b.add_flag("--quick", a.quick,
                   "the reduced sweep (the issue's targets and the harsh case)");
        b.add_option("--subject", a.subject, "the synthetic subject")
            ->type_name("N")
            ->check(within(0, 10000));
        b.add_option("--csv", a.csv, "also write the table as CSV (for a plot)")->type_name("FILE");
        b.add_option("--only", a.only, "only the conditions whose name contains TEXT")
            ->type_name("TEXT");
      },
      [](const BenchArgs& a) {
        return benchRobustness(a.durationS, a.dir, a.quick, a.subject, a.csv, a.only);
      });
  bench(
      "enroll",
      "per subject: a 1080p face scan enrolled by `nasion enroll` (time, peak memory), the "
      "enrolled PHM against the true one, and the protocol session's target error tracked with "
      "the enrolled and the true PHM",
      [](CLI::App& b, BenchArgs& a) {
        a.subjects = 3;
        b.add_option("--subjects", a.subjects, "subjects K..K+N-1")
            ->type_name("N")
            ->check(within(1, 10000));
        b.add_option("--from", a.from, "the first subject")
            ->type_name("K")
            ->check(within(0, 10000));
        durationOption(b, a, 20);
        dirOption(b, a, "/tmp/nasion-bench");
      },
      [](const BenchArgs& a) { return benchEnroll(a.subjects, a.from, a.durationS, a.dir); });
}

}  // namespace

Run addBench(CLI::App& cmd) {
  cmd.footer("Benchmarks print figures and never fail on speed.");
  Benches bench{cmd, {}};
  addComponentBenches(bench);
  addSystemBenches(bench);
  // Not require_subcommand(): CLI11 would then report a missing benchmark before naming a wrong
  // one ("nasion bench frob").
  return [runs = std::move(bench.runs)] {
    std::string names;
    for (const auto& [b, run] : runs) {
      if (b->parsed()) return run();
      names += (names.empty() ? "" : ", ") + b->get_name();
    }
    return usageError("bench", "give a benchmark: " + names);
  };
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
