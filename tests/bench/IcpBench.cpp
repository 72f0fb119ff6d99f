// bench_icp SESSION_DIR [--frames N]: point-to-plane ICP of the PHM face against the same depth
// frames (both NFOV depth cameras of a synthetic session, with ground truth), from the same
// perturbed start, three ways:
//   ours      the tracker's depth term (projective association, Huber, gate 15 -> 3.75 mm);
//   ours-kd   the same Gauss-Newton with nearest-neighbour association through a KD-tree
//             (nanoflann) over the depth points: the alternative to projective association,
//             measured here to choose between the two;
//   open3d    Open3D 0.16's RegistrationICP, point-to-plane with a Huber kernel, the PHM face as
//             source and the depth cloud (normals estimated by Open3D) as target.
// Prints the error against the truth (head origin mm, rotation deg) and the time per frame of
// each; never asserts. Built only when Open3D is installed (toolchain/packages-bench.txt).
#include <open3d/Open3D.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "BenchSession.hpp"
#include "nasion/firmware/TrackStage.hpp"
#include "nasion/hal/camera/CapturePairer.hpp"
#include "nasion/hal/camera/recorded/RecordedSource.hpp"
#include "nasion/tracking/core/Random.hpp"
#include "nasion/tracking/eval/Eval.hpp"

namespace nasion {
namespace {

using core::Se3;
using core::Vec3;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

struct Cloud {
  std::vector<Vec3> pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return pts[i][static_cast<Eigen::Index>(d)];
  }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Cloud>, Cloud, 3>;

// The tracker's depth Gauss-Newton with KD-tree association (everything else as in solve()).
bool icpKd(const track::Tracker& tr, const Cloud& cloud, const KdTree& kd, Se3& T) {
  const auto pts = tr.facePoints();
  const auto nrm = tr.faceNormals();
  const track::TrackerConfig& c = tr.config();
  const double wd = 1.0 / (c.depthSigmaMm * c.depthSigmaMm);
  for (int it = 0; it < c.iterations; ++it) {
    const double gate = it < 2 ? c.depthGateMm : (it < 4 ? 0.5 : 0.25) * c.depthGateMm;
    core::Mat6 H = core::Mat6::Zero();
    core::Vec6 g = core::Vec6::Zero();
    int n = 0;
    for (std::size_t j = 0; j < pts.size(); ++j) {
      const Vec3 pr = T * pts[j];
      const Vec3 nr = T.rotationMatrix() * nrm[j];
      bool visible = false;
      for (int cam = 0; cam < 2; ++cam) {
        const track::View& v = tr.rig().depth[cam];
        const Vec3 qd = v.cam_T_ref * pr;
        if ((v.cam_T_ref.rotationMatrix() * nr).dot(qd) < 0) visible = true;
      }
      if (!visible) continue;
      std::size_t idx = 0;
      double d2 = 0;
      nanoflann::KNNResultSet<double> rs(1);
      rs.init(&idx, &d2);
      kd.findNeighbors(rs, pr.data(), nanoflann::SearchParams());
      if (std::sqrt(d2) > gate) continue;
      const double e = nr.dot(pr - cloud.pts[idx]);
      core::Vec6 J;
      J << nr, core::hat(pr) * nr;
      const double hw = std::abs(e) <= c.depthHuberMm ? 1.0 : c.depthHuberMm / std::abs(e);
      H += (wd * hw) * J * J.transpose();
      g += (wd * hw) * J * e;
      ++n;
    }
    if (n < 6) return false;
    const core::Vec6 delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) return false;
    T = Se3::exp(delta) * T;
    if (delta.head<3>().norm() < 1e-3 && delta.tail<3>().norm() < 1e-6) break;
  }
  return true;
}

struct Result {
  std::vector<double> mm, deg, ms, msExtra;
  int failed = 0;
  void add(const Se3& est, const Se3& truth, double t) {
    mm.push_back((est.translation() - truth.translation()).norm());
    deg.push_back((est * truth.inverse()).log().tail<3>().norm() * 180.0 / M_PI);
    ms.push_back(t);
  }
};

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

int run(const std::string& dir, int frames) {
  auto bs = bench::BenchSession::open(dir, 8);
  if (!bs.ok()) {
    std::fprintf(stderr, "bench_icp: %s\n", bs.error().message.c_str());
    return 1;
  }
  const auto& m = bs->source[0];
  const auto& s = bs->source[1];
  const hal::DeviceConfig& mc = m->info().config;
  const track::RigViews& views = bs->views;
  const auto& truthAt = bs->truthAt;
  const phm::HeadModel& model = bs->phm;
  auto det = landmarks::Detector::create();
  if (!det.ok()) return 1;
  track::TrackerConfig tc;
  tc.method = track::Method::DepthPhm;
  track::Tracker tracker(tc, views, model, **det);

  hal::PairingConfig pc;
  pc.fps = mc.fps;
  pc.subordinateDelayUs = s->info().config.subordinateDelayOffMasterUs;
  hal::SourcePairer pairer(*m, *s, pc);  // the one pairing of every path
  hal::CapturePair pair;
  core::SplitMix64 rng(42);
  Result ours, kd, o3d;
  std::size_t cloudPoints = 0;
  int k = 0, used = 0;
  while (used < frames && pairer.next(pair)) {
    if (k++ % 7 != 0) continue;  // spread over the protocol
    const auto it = truthAt.find(pair.master.capture.deviceTimestampUs);
    if (it == truthAt.end()) continue;
    const Se3 gt = it->second;
    track::CameraInput in[2];
    in[0].depth = pair.master.capture.depth.u16();
    in[1].depth = pair.subordinate.capture.depth.u16();
    // The same start for all: the truth moved by 4 mm and turned by 2 degrees about the head's
    // own origin, in random directions (a poor prediction).
    const Vec3 dt = Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()).normalized() * 4.0;
    const Vec3 dr =
        Vec3(rng.symmetric(), rng.symmetric(), rng.symmetric()).normalized() * (2.0 * M_PI / 180.0);
    core::Vec6 tw;
    tw << dt, dr;
    const Se3 start = gt * Se3::exp(tw);
    ++used;

    // ours: projective association.
    Se3 T = start;
    track::Quality q;
    auto t0 = Clock::now();
    const bool ok = tracker.icp(in, T, tc.iterations, q);
    const double tOurs = msSince(t0);
    if (ok) {
      ours.add(T, gt, tOurs);
    } else {
      ++ours.failed;
    }

    // The depth cloud in S_ref: every depth pixel of both cameras within 200 mm of the start's
    // face centre (the same pixels the projective association can reach).
    Vec3 centre = Vec3::Zero();
    for (const Vec3& p : tracker.facePoints()) centre += p;
    centre = start * (centre / static_cast<double>(tracker.facePoints().size()));
    Cloud cloud;
    t0 = Clock::now();
    for (int c = 0; c < 2; ++c) {
      const track::View& v = views.depth[c];
      const auto rays = tracker.depthRays(c);
      const Se3 ref_T_cam = v.cam_T_ref.inverse();
      for (std::size_t px = 0; px < rays.size(); ++px) {
        const std::uint16_t z = in[c].depth[px];
        if (z == 0 || rays[px].z() == 0) continue;
        const Vec3 p = ref_T_cam * (rays[px].cast<double>() * static_cast<double>(z));
        if ((p - centre).norm() < 200.0) cloud.pts.push_back(p);
      }
    }
    const double tCloud = msSince(t0);
    cloudPoints += cloud.pts.size();

    // ours-kd: the same solve, KD-tree association (tree built per frame).
    t0 = Clock::now();
    KdTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    tree.buildIndex();
    T = start;
    const bool okKd = icpKd(tracker, cloud, tree, T);
    const double tKd = msSince(t0);
    if (okKd) {
      kd.add(T, gt, tKd);
      kd.msExtra.push_back(tCloud);
    } else {
      ++kd.failed;
    }

    // Open3D: PHM face (source, S_head) -> depth cloud (target, normals estimated), from start.
    open3d::geometry::PointCloud src, dst;
    src.points_.assign(tracker.facePoints().begin(), tracker.facePoints().end());
    dst.points_ = cloud.pts;
    t0 = Clock::now();
    dst.EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(10.0, 30));
    dst.OrientNormalsTowardsCameraLocation(views.depth[0].cam_T_ref.inverse().translation());
    const double tNormals = msSince(t0);
    t0 = Clock::now();
    namespace reg = open3d::pipelines::registration;
    const auto r = reg::RegistrationICP(
        src, dst, tc.depthGateMm, start.matrix(),
        reg::TransformationEstimationPointToPlane(std::make_shared<reg::HuberLoss>(3.0)),
        reg::ICPConvergenceCriteria(1e-6, 1e-6, 30));
    const double tO3d = msSince(t0);
    if (r.fitness_ > 0) {
      const Eigen::Matrix4d M = r.transformation_;
      const Se3 est(Eigen::Quaterniond(M.topLeftCorner<3, 3>()).normalized(),
                    M.topRightCorner<3, 1>());
      o3d.add(est, gt, tO3d);
      o3d.msExtra.push_back(tNormals);
    } else {
      ++o3d.failed;
    }
  }
  std::printf(
      "bench_icp: %s: %d frames (every 7th pair), start = truth + 4 mm / 2 deg, %.0f depth "
      "points per frame within 200 mm, %zu PHM face points; one core\n",
      dir.c_str(), used, static_cast<double>(cloudPoints) / std::max(1, used),
      tracker.facePoints().size());
  std::printf("  %-34s %9s %9s %9s %9s %9s %9s %7s\n", "method", "mm p50", "mm p90", "deg p50",
              "deg p90", "ms p50", "ms p99", "failed");
  const auto row = [](const char* name, const Result& r) {
    std::printf("  %-34s %9.3f %9.3f %9.3f %9.3f %9.3f %9.3f %7d\n", name, pct(r.mm, 0.5),
                pct(r.mm, 0.9), pct(r.deg, 0.5), pct(r.deg, 0.9), pct(r.ms, 0.5), pct(r.ms, 0.99),
                r.failed);
  };
  row("ours (projective association)", ours);
  row("ours-kd (nanoflann KD-tree)", kd);
  row("open3d RegistrationICP", o3d);
  std::printf(
      "  not in the times above: the cloud for ours-kd and Open3D %.3f ms p50; Open3D's "
      "normal estimation %.3f ms p50\n",
      pct(kd.msExtra, 0.5), pct(o3d.msExtra, 0.5));
  std::printf(
      "  speed ratio open3d / ours (ICP alone): %.1fx; with Open3D's normals and the "
      "cloud: %.1fx\n",
      pct(o3d.ms, 0.5) / std::max(1e-9, pct(ours.ms, 0.5)),
      (pct(o3d.ms, 0.5) + pct(o3d.msExtra, 0.5) + pct(kd.msExtra, 0.5)) /
          std::max(1e-9, pct(ours.ms, 0.5)));
  return 0;
}

}  // namespace
}  // namespace nasion

int main(int argc, char** argv) {
  std::string dir;
  int frames = 100;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--help" || a == "-h") {
      std::printf("usage: bench_icp SESSION_DIR [--frames N]\n");
      return 0;
    } else {
      dir = a;
    }
  }
  if (dir.empty()) {
    std::fprintf(stderr, "usage: bench_icp SESSION_DIR [--frames N]\n");
    return 2;
  }
  return nasion::run(dir, frames);
}
