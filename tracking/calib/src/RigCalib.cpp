#include "nasion/tracking/calib/RigCalib.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <opencv2/calib3d.hpp>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace nasion::calib {

const char* toString(RigCalibStatus s) noexcept {
  switch (s) {
    case RigCalibStatus::Ok:
      return "ok";
    case RigCalibStatus::TooFewViews:
      return "too few views";
    case RigCalibStatus::DegenerateCoverage:
      return "degenerate coverage";
    case RigCalibStatus::NotConverged:
      return "not converged";
  }
  return "?";
}

namespace {

using core::Intrinsics;
using core::Mat3;
using core::Mat6;
using core::Se3;
using core::Vec2;
using core::Vec3;
using core::Vec6;
using Mat26 = Eigen::Matrix<double, 2, 6>;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// d(T p)/d(delta) of a left perturbation at the transformed point q = T p: [I, -[q]x].
Eigen::Matrix<double, 3, 6> pointJacobian(const Vec3& q) {
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>().setIdentity();
  J.rightCols<3>() = -core::hat(q);
  return J;
}

// One corner's reprojection residual (px) in camera `cam` (0 master, 1 subordinate), with its
// Jacobians with respect to the board pose (Jb) and, for the subordinate, ref_T_sub (Je), both
// left perturbations.
bool cornerResidual(const Intrinsics& K, const Se3& ref_T_board, const Se3& sub_T_ref, int cam,
                    const Vec3& X, const Vec2& px, Vec2& r, Mat26* Jb, Mat26* Je) {
  const Vec3 q = ref_T_board * X;
  const Vec3 p = cam == 0 ? q : sub_T_ref * q;
  Vec2 uv;
  core::Mat23 Jp;
  if (!core::project(K, p, uv, Jb != nullptr ? &Jp : nullptr)) return false;
  r = uv - px;
  if (Jb == nullptr) return true;
  const Eigen::Matrix<double, 3, 6> Jq = pointJacobian(q);
  if (cam == 0) {
    *Jb = Jp * Jq;
    if (Je != nullptr) Je->setZero();
  } else {
    const Mat3 R = sub_T_ref.rotationMatrix();
    *Jb = Jp * R * Jq;
    if (Je != nullptr) *Je = -(*Jb);
  }
  return true;
}

double huberWeight(double s, double k) {
  return s <= k ? 1.0 : k / s;
}
double huberCost(double s, double k) {
  return s <= k ? 0.5 * s * s : k * (s - 0.5 * k);
}

struct Obs {
  int view = 0, cam = 0;
  Vec3 X;
  Vec2 px;
  bool inlier = true;
};

// The joint problem over the active views.
struct Problem {
  const Intrinsics* K = nullptr;
  std::vector<Obs> obs;
  std::vector<Se3> boards;  // ref_T_board per view
  std::vector<bool> active;
  Se3 ref_T_sub;
  double huber = 1.0;

  double cost(const Se3& e, const std::vector<Se3>& b) const {
    const Se3 s = e.inverse();
    double c = 0;
    for (const Obs& o : obs) {
      if (!o.inlier || !active[static_cast<std::size_t>(o.view)]) continue;
      Vec2 r;
      if (!cornerResidual(K[o.cam], b[static_cast<std::size_t>(o.view)], s, o.cam, o.X, o.px, r,
                          nullptr, nullptr))
        c += huberCost(1e3, huber);  // left the lens model: a large, finite penalty
      else
        c += huberCost(r.norm(), huber);
    }
    return c;
  }

  // Normal equations: per view Hvv, Hve, bv; and Hee, be. Returns the weighted residual sum of
  // squares and counts the residuals.
  struct Normal {
    std::vector<Mat6> Hvv, Hve;
    std::vector<Vec6> bv;
    Mat6 Hee = Mat6::Zero();
    Vec6 be = Vec6::Zero();
    double wrss = 0;
    int n = 0;
  };
  Normal build() const {
    Normal ne;
    const std::size_t V = boards.size();
    ne.Hvv.assign(V, Mat6::Zero());
    ne.Hve.assign(V, Mat6::Zero());
    ne.bv.assign(V, Vec6::Zero());
    const Se3 s = ref_T_sub.inverse();
    for (const Obs& o : obs) {
      const auto v = static_cast<std::size_t>(o.view);
      if (!o.inlier || !active[v]) continue;
      Vec2 r;
      Mat26 Jb, Je;
      if (!cornerResidual(K[o.cam], boards[v], s, o.cam, o.X, o.px, r, &Jb, &Je)) continue;
      const double w = huberWeight(r.norm(), huber);
      ne.Hvv[v] += w * Jb.transpose() * Jb;
      ne.bv[v] += w * Jb.transpose() * r;
      if (o.cam == 1) {
        ne.Hve[v] += w * Jb.transpose() * Je;
        ne.Hee += w * Je.transpose() * Je;
        ne.be += w * Je.transpose() * r;
      }
      ne.wrss += w * r.squaredNorm();
      ++ne.n;
    }
    return ne;
  }

  // Schur complement on the extrinsic: S and g, with the views' damped blocks.
  static void schur(const Normal& ne, const std::vector<bool>& active, double lambda, Mat6& S,
                    Vec6& g, std::vector<Mat6>* HvvInv) {
    S = ne.Hee + lambda * Mat6::Identity();
    g = ne.be;
    if (HvvInv != nullptr) HvvInv->assign(ne.Hvv.size(), Mat6::Zero());
    for (std::size_t v = 0; v < ne.Hvv.size(); ++v) {
      if (!active[v]) continue;
      const Mat6 inv = (ne.Hvv[v] + lambda * Mat6::Identity()).inverse();
      S -= ne.Hve[v].transpose() * inv * ne.Hve[v];
      g -= ne.Hve[v].transpose() * inv * ne.bv[v];
      if (HvvInv != nullptr) (*HvvInv)[v] = inv;
    }
  }

  // Levenberg-Marquardt; returns the iterations taken (negative when it did not converge).
  int solve(int maxIterations) {
    double lambda = 1e-3;
    double c = cost(ref_T_sub, boards);
    for (int it = 1; it <= maxIterations; ++it) {
      const Normal ne = build();
      bool accepted = false;
      for (int attempt = 0; attempt < 10 && !accepted; ++attempt) {
        Mat6 S;
        Vec6 g;
        std::vector<Mat6> inv;
        schur(ne, active, lambda, S, g, &inv);
        const Vec6 de = -S.ldlt().solve(g);
        std::vector<Se3> nb = boards;
        double step = de.squaredNorm();
        for (std::size_t v = 0; v < boards.size(); ++v) {
          if (!active[v]) continue;
          const Vec6 dv = -inv[v] * (ne.bv[v] + ne.Hve[v] * de);
          nb[v] = Se3::exp(dv) * boards[v];
          step += dv.squaredNorm();
        }
        const Se3 ne2 = Se3::exp(de) * ref_T_sub;
        const double c2 = cost(ne2, nb);
        if (c2 <= c) {
          boards = std::move(nb);
          ref_T_sub = ne2;
          accepted = true;
          lambda = std::max(lambda / 3.0, 1e-9);
          const bool done = c - c2 < 1e-10 * std::max(c, 1.0) || step < 1e-16;
          c = c2;
          if (done) return it;
        } else {
          lambda *= 4.0;
        }
      }
      if (!accepted) return it;  // no step lowers the cost: a minimum to numerical precision
    }
    return -maxIterations;
  }
};

// Gauss-Newton on one camera's reprojection (the camera at S_ref of cornerResidual's cam 0).
void refineSingle(const Intrinsics& K, const std::vector<Vec3>& X, const std::vector<Vec2>& px,
                  Se3& T) {
  for (int it = 0; it < 10; ++it) {
    Mat6 H = Mat6::Zero();
    Vec6 b = Vec6::Zero();
    for (std::size_t i = 0; i < X.size(); ++i) {
      Vec2 r;
      Mat26 J;
      if (!cornerResidual(K, T, Se3(), 0, X[i], px[i], r, &J, nullptr)) continue;
      H += J.transpose() * J;
      b += J.transpose() * r;
    }
    const Vec6 d = -(H + 1e-9 * Mat6::Identity()).ldlt().solve(b);
    T = Se3::exp(d) * T;
    if (d.squaredNorm() < 1e-18) return;
  }
}

double medianOf(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char s[256];
  std::snprintf(s, sizeof s, f, a, b, c);
  return s;
}

}  // namespace

bool estimateBoardPose(const BoardSpec& board, const BoardCorners& c, const Intrinsics& K,
                       Se3& cam_T_board, double* rmsPx) {
  if (c.size() < 4) return false;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  std::vector<Vec3> X;
  std::vector<Vec2> px;
  for (std::size_t i = 0; i < c.size(); ++i) {
    Vec2 xy;
    if (!core::unprojectNormalized(K, c.px[i], xy)) continue;
    const Vec3 p = board.corner(c.ids[i]);
    obj.emplace_back(p.x(), p.y(), p.z());
    img.emplace_back(xy.x(), xy.y());
    X.push_back(p);
    px.push_back(c.px[i]);
  }
  if (obj.size() < 4) return false;
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(obj, img, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvec, tvec, false,
                    cv::SOLVEPNP_IPPE))
    return false;
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  Mat3 R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = Rcv.at<double>(i, j);
  cam_T_board = Se3(R, Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  refineSingle(K, X, px, cam_T_board);
  if (rmsPx != nullptr) {
    double s = 0;
    for (std::size_t i = 0; i < X.size(); ++i) {
      Vec2 r;
      if (cornerResidual(K, cam_T_board, Se3(), 0, X[i], px[i], r, nullptr, nullptr))
        s += r.squaredNorm();
    }
    *rmsPx = std::sqrt(s / static_cast<double>(X.size()));
  }
  return true;
}

namespace {

// Views with the board in both cameras, each with its PnP poses; the others get their reason.
struct Initial {
  std::vector<std::size_t> index;  // into the input views
  std::vector<Se3> ref_T_board, sub_T_board;
};

Initial initialPoses(const BoardSpec& board, const std::vector<RigView>& views,
                     const Intrinsics K[2], const RigCalibOptions& o, RigCalibResult& res) {
  Initial in;
  static const char* const kCam[2] = {"master", "subordinate"};
  for (std::size_t i = 0; i < views.size(); ++i) {
    RigViewReport& rep = res.views[i];
    Se3 T[2];
    for (int c = 0; c < 2 && rep.reason.empty(); ++c) {
      const BoardCorners& bc = views[i].cam[c];
      if (bc.size() == 0)
        rep.reason = std::string(kCam[c]) + ": " +
                     (views[i].missing[c].empty() ? "no board" : views[i].missing[c]);
      else if (static_cast<int>(bc.size()) < o.minCornersPerCamera)
        rep.reason = std::string(kCam[c]) + ": " + std::to_string(bc.size()) + " corners (< " +
                     std::to_string(o.minCornersPerCamera) + ")";
      else if (!estimateBoardPose(board, bc, K[c], T[c]))
        rep.reason = std::string(kCam[c]) + ": no board pose from its corners";
    }
    if (!rep.reason.empty()) continue;
    in.index.push_back(i);
    in.ref_T_board.push_back(T[0]);
    in.sub_T_board.push_back(T[1]);
  }
  return in;
}

// The per-view candidate ref_T_sub that explains the subordinate's corners of every view best
// (robust to a few bad views).
Se3 initialExtrinsic(const BoardSpec& board, const std::vector<RigView>& views, const Initial& in,
                     const Intrinsics& Ksub, double huber) {
  Se3 best;
  double bestCost = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < in.index.size(); ++k) {
    const Se3 e = in.ref_T_board[k] * in.sub_T_board[k].inverse();
    const Se3 s = e.inverse();
    double c = 0;
    for (std::size_t v = 0; v < in.index.size(); ++v) {
      const BoardCorners& bc = views[in.index[v]].cam[1];
      for (std::size_t j = 0; j < bc.size(); ++j) {
        Vec2 r;
        c += cornerResidual(Ksub, in.ref_T_board[v], s, 1, board.corner(bc.ids[j]), bc.px[j], r,
                            nullptr, nullptr)
                 ? huberCost(r.norm(), huber)
                 : huberCost(1e3, huber);
      }
    }
    if (c < bestCost) {
      bestCost = c;
      best = e;
    }
  }
  return best;
}

void computeCoverage(const Problem& p, const std::vector<std::size_t>& index, const Intrinsics K[2],
                     const BoardSpec& board, RigCalibResult& res) {
  constexpr int kGx = 16, kGy = 9;
  constexpr std::size_t kCells = static_cast<std::size_t>(kGx) * kGy;
  std::vector<bool> cell[2] = {std::vector<bool>(kCells), std::vector<bool>(kCells)};
  for (const Obs& o : p.obs) {
    if (!o.inlier || !p.active[static_cast<std::size_t>(o.view)]) continue;
    const int gx = std::clamp(static_cast<int>(o.px.x() / K[o.cam].width * kGx), 0, kGx - 1);
    const int gy = std::clamp(static_cast<int>(o.px.y() / K[o.cam].height * kGy), 0, kGy - 1);
    const int at = gy * kGx + gx;
    cell[o.cam][static_cast<std::size_t>(at)] = true;
  }
  for (int c = 0; c < 2; ++c)
    res.coverage[c] = static_cast<double>(std::count(cell[c].begin(), cell[c].end(), true)) /
                      static_cast<double>(kCells);
  const Vec3 centre(board.widthMm() / 2, board.heightMm() / 2, 0);
  std::vector<Vec3> normals;
  res.depthMinMm = std::numeric_limits<double>::infinity();
  res.depthMaxMm = -res.depthMinMm;
  for (std::size_t v = 0; v < index.size(); ++v) {
    if (!p.active[v]) continue;
    const double z = (p.boards[v] * centre).z();
    res.depthMinMm = std::min(res.depthMinMm, z);
    res.depthMaxMm = std::max(res.depthMaxMm, z);
    normals.push_back(p.boards[v].rotationMatrix().col(2));
  }
  res.tiltSpreadDeg = 0;
  for (std::size_t a = 0; a < normals.size(); ++a)
    for (std::size_t b = a + 1; b < normals.size(); ++b)
      res.tiltSpreadDeg =
          std::max(res.tiltSpreadDeg,
                   std::acos(std::clamp(normals[a].dot(normals[b]), -1.0, 1.0)) * kRadToDeg);
}

// Per-view RMS, view and corner rejection; returns whether anything was newly rejected.
bool rejectOutliers(Problem& p, const std::vector<std::size_t>& index, const RigCalibOptions& o,
                    RigCalibResult& res) {
  const std::size_t V = index.size();
  std::vector<double> ss[2] = {std::vector<double>(V, 0.0), std::vector<double>(V, 0.0)};
  std::vector<int> n[2] = {std::vector<int>(V, 0), std::vector<int>(V, 0)};
  std::vector<double> norms;
  const Se3 s = p.ref_T_sub.inverse();
  std::vector<double> err(p.obs.size(), 0.0);
  for (std::size_t i = 0; i < p.obs.size(); ++i) {
    const Obs& ob = p.obs[i];
    const auto v = static_cast<std::size_t>(ob.view);
    if (!p.active[v]) continue;
    Vec2 r;
    err[i] = cornerResidual(p.K[ob.cam], p.boards[v], s, ob.cam, ob.X, ob.px, r, nullptr, nullptr)
                 ? r.norm()
                 : 1e3;
    if (ob.inlier) norms.push_back(err[i]);
  }
  // Corners: beyond 5 robust sigmas (1.4826 MAD of the residual norms about 0), at least 1 px.
  const double limit = std::max(1.0, 5.0 * 1.4826 * medianOf(norms));
  bool changed = false;
  for (std::size_t i = 0; i < p.obs.size(); ++i) {
    Obs& ob = p.obs[i];
    const auto v = static_cast<std::size_t>(ob.view);
    if (!p.active[v] || !ob.inlier) continue;
    if (err[i] > limit) {
      ob.inlier = false;
      ++res.views[index[v]].outlierCorners;
      changed = true;
      continue;
    }
    ss[ob.cam][v] += err[i] * err[i];
    ++n[ob.cam][v];
  }
  std::vector<double> viewRms;
  for (std::size_t v = 0; v < V; ++v) {
    RigViewReport& rep = res.views[index[v]];
    for (int c = 0; c < 2; ++c) rep.rmsPx[c] = n[c][v] > 0 ? std::sqrt(ss[c][v] / n[c][v]) : 0.0;
    if (p.active[v]) viewRms.push_back(std::max(rep.rmsPx[0], rep.rmsPx[1]));
  }
  const double viewLimit = std::max(o.rejectViewPx, 3.0 * medianOf(viewRms));
  for (std::size_t v = 0; v < V; ++v) {
    RigViewReport& rep = res.views[index[v]];
    const double worst = std::max(rep.rmsPx[0], rep.rmsPx[1]);
    if (p.active[v] && worst > viewLimit) {
      p.active[v] = false;
      rep.reason = fmt("reprojection RMS %.2f px above the limit %.2f px", worst, viewLimit);
      changed = true;
    }
  }
  return changed;
}

void finish(Problem& p, const std::vector<std::size_t>& index, RigCalibResult& res) {
  const Problem::Normal ne = p.build();
  Mat6 S;
  Vec6 g;
  Problem::schur(ne, p.active, 0.0, S, g, nullptr);
  int used = 0;
  for (std::size_t v = 0; v < index.size(); ++v) used += p.active[v] ? 1 : 0;
  const int dof = std::max(1, ne.n * 2 - 6 * used - 6);
  res.covariance = ne.wrss / dof * S.inverse();
  for (int i = 0; i < 6; ++i) res.sigma[i] = std::sqrt(std::max(0.0, res.covariance(i, i)));
  // The RMS reported is unweighted: what a reader compares with a detector's accuracy.
  double ss = 0;
  int n = 0;
  const Se3 s = p.ref_T_sub.inverse();
  for (const Obs& o : p.obs) {
    const auto v = static_cast<std::size_t>(o.view);
    if (!o.inlier || !p.active[v]) continue;
    Vec2 r;
    if (!cornerResidual(p.K[o.cam], p.boards[v], s, o.cam, o.X, o.px, r, nullptr, nullptr))
      continue;
    ss += r.squaredNorm();
    ++n;
  }
  res.rmsPx = n > 0 ? std::sqrt(ss / n) : 0.0;
  res.viewsUsed = used;
  res.ref_T_sub = p.ref_T_sub;
  for (std::size_t v = 0; v < index.size(); ++v) {
    RigViewReport& rep = res.views[index[v]];
    rep.used = p.active[v];
    rep.ref_T_board = p.boards[v];
  }
}

}  // namespace

RigCalibResult calibrateRig(const BoardSpec& board, const std::vector<RigView>& views,
                            const Intrinsics K[2], const RigCalibOptions& o) {
  RigCalibResult res;
  res.views.resize(views.size());
  for (std::size_t i = 0; i < views.size(); ++i) {
    res.views[i].tUs = views[i].tUs;
    for (int c = 0; c < 2; ++c) res.views[i].corners[c] = static_cast<int>(views[i].cam[c].size());
  }
  const Initial in = initialPoses(board, views, K, o, res);
  const auto tooFew = [&](int n) {
    res.status = RigCalibStatus::TooFewViews;
    res.message = std::to_string(n) + " synchronous views with the board in both cameras (need " +
                  std::to_string(o.minViews) +
                  "): record longer and move the board slowly through the field of view both "
                  "cameras share, at several distances and tilts, holding it still now and then";
    return res;
  };
  if (static_cast<int>(in.index.size()) < o.minViews)
    return tooFew(static_cast<int>(in.index.size()));

  Problem p;
  p.K = K;
  p.huber = o.huberPx;
  p.boards = in.ref_T_board;
  p.active.assign(in.index.size(), true);
  p.ref_T_sub = initialExtrinsic(board, views, in, K[1], o.huberPx);
  for (std::size_t v = 0; v < in.index.size(); ++v) {
    for (int c = 0; c < 2; ++c) {
      const BoardCorners& bc = views[in.index[v]].cam[c];
      for (std::size_t j = 0; j < bc.size(); ++j)
        p.obs.push_back({static_cast<int>(v), c, board.corner(bc.ids[j]), bc.px[j], true});
    }
  }
  int iterations = 0;
  for (int round = 0; round < 8; ++round) {
    const int it = p.solve(o.maxIterations);
    iterations += std::abs(it);
    if (it < 0) {
      res.status = RigCalibStatus::NotConverged;
      res.message = "the solve did not converge in " + std::to_string(o.maxIterations) +
                    " iterations: check the board SPEC and that both recordings are of the "
                    "same session";
      finish(p, in.index, res);
      return res;
    }
    if (!rejectOutliers(p, in.index, o, res)) break;
  }
  res.iterations = iterations;
  finish(p, in.index, res);
  computeCoverage(p, in.index, K, board, res);
  if (res.viewsUsed < o.minViews) return tooFew(res.viewsUsed);
  if (res.depthMaxMm - res.depthMinMm < o.minDepthSpreadMm) {
    res.status = RigCalibStatus::DegenerateCoverage;
    res.message =
        fmt("every view is at about one distance (%.0f..%.0f mm)", res.depthMinMm, res.depthMaxMm) +
        fmt(": move the board nearer and farther (a spread of at least %.0f mm)",
            o.minDepthSpreadMm);
    return res;
  }
  if (res.tiltSpreadDeg < o.minTiltSpreadDeg) {
    res.status = RigCalibStatus::DegenerateCoverage;
    res.message =
        fmt("every view has about one orientation (normals within %.1f deg)", res.tiltSpreadDeg) +
        fmt(": tilt the board left, right, up and down (a spread of at least %.0f "
            "deg)",
            o.minTiltSpreadDeg);
    return res;
  }
  res.status = RigCalibStatus::Ok;
  return res;
}

}  // namespace nasion::calib
