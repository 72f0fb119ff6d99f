#include "nasion/tracking/eval/Eval.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

#include "nasion/tracking/core/Interpolation.hpp"

namespace nasion::eval {

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

double angleDeg(const core::Quat& a, const core::Quat& b) {
  return core::logSo3(a * b.conjugate()).norm() * kRadToDeg;
}

// Reference pose at time t by interpolation between its valid neighbours (false if none close).
bool poseAt(const std::vector<Sample>& ref, std::int64_t t, std::int64_t maxGapUs, core::Se3& out,
            const Sample** seg) {
  const auto it = std::lower_bound(ref.begin(), ref.end(), t,
                                   [](const Sample& s, std::int64_t v) { return s.tUs < v; });
  if (it == ref.end() || it == ref.begin()) {
    if (it != ref.end() && it->tUs == t && it->valid) {
      out = it->pose;
      if (seg) *seg = &*it;
      return true;
    }
    return false;
  }
  const Sample& b = *it;
  const Sample& a = *(it - 1);
  if (b.tUs == t && b.valid) {
    out = b.pose;
    if (seg) *seg = &b;
    return true;
  }
  if (!a.valid || !b.valid || b.tUs - a.tUs > maxGapUs) return false;
  const double f = static_cast<double>(t - a.tUs) / static_cast<double>(b.tUs - a.tUs);
  out = core::Se3(core::slerp(a.pose.rotation(), b.pose.rotation(), f),
                  a.pose.translation() * (1 - f) + b.pose.translation() * f);
  if (seg) *seg = f < 0.5 ? &a : &b;
  return true;
}

Report score(const std::vector<Sample>& est, const std::vector<Sample>& ref, std::int64_t offsetUs,
             std::int64_t maxGapUs, const core::Se3& A, const core::Se3& B) {
  // est ~ A * ref(t + offset) * B
  Report r;
  std::map<std::string, std::pair<Errors, std::pair<double, double>>> dof;
  double st = 0, sr = 0;
  for (const Sample& e : est) {
    core::Se3 rp;
    const Sample* seg = nullptr;
    if (!poseAt(ref, e.tUs + offsetUs, maxGapUs, rp, &seg)) continue;  // no reference here
    ++r.overall.frames;
    auto& d = dof[seg && !seg->segment.empty() ? seg->segment : std::string("all")];
    ++d.first.frames;
    if (!e.valid) continue;
    ++r.overall.valid;
    ++d.first.valid;
    const core::Se3 truth = A * rp * B;
    const double et = (e.pose.translation() - truth.translation()).norm();
    const double er = angleDeg(e.pose.rotation(), truth.rotation());
    st += et * et;
    sr += er * er;
    d.second.first += et * et;
    d.second.second += er * er;
    r.translationErrorMm.push_back(et);
    r.rotationErrorDeg.push_back(er);
    r.errorTimesUs.push_back(e.tUs);
  }
  const auto finish = [](Errors& x, double se, double sre) {
    x.translationRmsdMm = x.valid ? std::sqrt(se / static_cast<double>(x.valid)) : 0;
    x.rotationRmsdDeg = x.valid ? std::sqrt(sre / static_cast<double>(x.valid)) : 0;
    x.failureRatePct =
        x.frames ? 100.0 * static_cast<double>(x.frames - x.valid) / static_cast<double>(x.frames)
                 : 0;
  };
  finish(r.overall, st, sr);
  for (auto& [name, d] : dof) {
    finish(d.first, d.second.first, d.second.second);
    r.perDof.push_back({name, d.first});
  }
  return r;
}

// B given A, with est_i ~ A ref_i B: the mean of R_i^-1 A^-1 E_i, rotation; translation by least
// squares:
//   E_t = A_R R_R B_t + A_R R_t + A_t  ->  (A_R R_R) B_t = E_t - A_R R_t - A_t.
void solveB(const std::vector<core::Se3>& E, const std::vector<core::Se3>& R, const core::Se3& A,
            core::Se3& B) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  core::Mat3 H = core::Mat3::Zero();
  core::Vec3 g = core::Vec3::Zero();
  for (std::size_t i = 0; i < E.size(); ++i) {
    const core::Se3 Bi = R[i].inverse() * A.inverse() * E[i];
    Eigen::Vector4d q(Bi.rotation().w(), Bi.rotation().x(), Bi.rotation().y(), Bi.rotation().z());
    if (q(0) < 0) q = -q;
    M += q * q.transpose();
    const core::Mat3 Mi = (A.rotation() * R[i].rotation()).toRotationMatrix();
    const core::Vec3 rhs = E[i].translation() - A.rotation() * R[i].translation() - A.translation();
    H += Mi.transpose() * Mi;
    g += Mi.transpose() * rhs;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  const Eigen::Vector4d q = es.eigenvectors().col(3);
  B = core::Se3(core::Quat(q(0), q(1), q(2), q(3)), H.ldlt().solve(g));
}

// Least-squares A, B with est_i ~ A ref_i B (alternating closed-form updates; rotations by
// quaternion averaging, translations by linear least squares).
// A and B are the starting point and the result.
void solveAB(const std::vector<core::Se3>& E, const std::vector<core::Se3>& R, core::Se3& A,
             core::Se3& B, int iterations) {
  const std::size_t n = E.size();
  for (int it = 0; it < iterations; ++it) {
    // A = mean of E_i B^-1 R_i^-1.
    {
      Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
      core::Vec3 t = core::Vec3::Zero();
      for (std::size_t i = 0; i < n; ++i) {
        const core::Se3 Ai = E[i] * (R[i] * B).inverse();
        const Eigen::Vector4d q(Ai.rotation().w(), Ai.rotation().x(), Ai.rotation().y(),
                                Ai.rotation().z());
        M += (q(0) < 0 ? -q : q) * (q(0) < 0 ? -q : q).transpose();
        t += Ai.translation();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
      const Eigen::Vector4d q = es.eigenvectors().col(3);
      const core::Quat qa(q(0), q(1), q(2), q(3));
      // Translation: E_t = R_A (R_R B_t + R_t) + A_t -> A_t = mean(E_t - R_A (R_R B_t + R_t)).
      core::Vec3 ta = core::Vec3::Zero();
      for (std::size_t i = 0; i < n; ++i) ta += E[i].translation() - qa * (R[i] * B.translation());
      A = core::Se3(qa, ta / static_cast<double>(n));
    }
    solveB(E, R, A, B);
  }
}

}  // namespace

core::Expected<std::vector<Sample>> loadSamples(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::makeError(path + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  auto rows = core::parsePoseCsv(text, path);
  if (!rows.ok()) return rows.error();
  // The optional segment column.
  int segCol = -1;
  std::vector<std::string> segments;
  {
    std::istringstream in(text);
    std::string line;
    std::getline(in, line);
    std::istringstream hs(line);
    std::string col;
    int k = 0;
    while (std::getline(hs, col, ',')) {
      if (col == "segment") segCol = k;
      ++k;
    }
    if (segCol >= 0) {
      while (std::getline(in, line)) {
        if (line.empty()) continue;
        std::istringstream ls(line);
        std::string v;
        for (int c = 0; c <= segCol && std::getline(ls, v, ','); ++c) {
        }
        if (!v.empty() && v.back() == '\r') v.pop_back();
        segments.push_back(v);
      }
    }
  }
  std::vector<Sample> out;
  out.reserve(rows->size());
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const auto& r = (*rows)[i];
    out.push_back(
        {r.tUs, r.valid, r.ref_T_head, i < segments.size() ? segments[i] : std::string()});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Sample& a, const Sample& b) { return a.tUs < b.tUs; });
  return out;
}

Report compare(const std::vector<Sample>& est, const std::vector<Sample>& ref,
               std::int64_t toleranceUs) {
  return score(est, ref, 0, toleranceUs, core::Se3(), core::Se3());
}

namespace {
constexpr std::int64_t kMaxAbsTimeUs = 1'000'000'000'000'000'000;
}  // namespace

core::Expected<Report> compareAligned(const std::vector<Sample>& est,
                                      const std::vector<Sample>& ref, double maxOffsetMs) {
  // 1. Time: cross-correlate the angular speeds (frame-independent) on a 10 ms grid.
  const auto speed = [](const std::vector<Sample>& s, std::int64_t t0, int n, std::int64_t step) {
    std::vector<double> v(static_cast<std::size_t>(n), 0.0);
    for (int k = 0; k < n; ++k) {
      core::Se3 a, b;
      const std::int64_t t = t0 + k * step;
      if (poseAt(s, t, 200'000, a, nullptr) && poseAt(s, t + step, 200'000, b, nullptr))
        v[static_cast<std::size_t>(k)] = angleDeg(a.rotation(), b.rotation());
    }
    return v;
  };
  Report best;
  if (est.size() < kMinAlignPairs || ref.size() < kMinAlignPairs) {
    return core::makeError("alignment: " + std::to_string(est.size()) + " estimated and " +
                           std::to_string(ref.size()) + " reference poses, at least " +
                           std::to_string(kMinAlignPairs) + " of each needed");
  }
  constexpr std::int64_t kStep = 10'000;
  // Sorted: the ends bound every time. Beyond 1e18 us (31,000 years) the offsets below could
  // overflow int64.
  for (const std::int64_t t : {est.front().tUs, est.back().tUs, ref.front().tUs, ref.back().tUs}) {
    if (t > kMaxAbsTimeUs || t < -kMaxAbsTimeUs)
      return core::makeError("alignment: t_us " + std::to_string(t) + " is out of range");
  }
  const std::int64_t t0 = est.front().tUs;
  // In double: the two ends may be any int64 (the CSV's t_us), their difference not.
  const double spanS = (static_cast<double>(est.back().tUs) - static_cast<double>(t0)) * 1e-6;
  if (!(spanS <= kMaxAlignSpanS)) {
    return core::makeError("alignment: the poses span " + std::to_string(spanS) +
                           " s of device time, more than the " +
                           std::to_string(static_cast<int>(kMaxAlignSpanS)) +
                           " s the alignment handles (a wrong t_us column or clock?)");
  }
  const int n = static_cast<int>((est.back().tUs - t0) / kStep);
  const auto se = speed(est, t0, n, kStep);
  const int maxLag = static_cast<int>(maxOffsetMs * 1000 / kStep);
  double bestCorr = -1e30;
  std::int64_t lag0 = 0;
  const std::int64_t refShift =
      ref.front().tUs - t0;  // start the search where the clocks' ranges overlap
  for (int L = -maxLag; L <= maxLag; ++L) {
    const std::int64_t off = refShift + L * kStep;
    const auto sr = speed(ref, t0 + off, n, kStep);
    double c = 0;
    for (int k = 0; k < n; ++k)
      c += se[static_cast<std::size_t>(k)] * sr[static_cast<std::size_t>(k)];
    if (c > bestCorr) {
      bestCorr = c;
      lag0 = off;
    }
  }
  // 2. Grid search of dt around the peak (0.5 ms steps, +-20 ms), each with the spatial alignment
  //    (alternating closed-form updates, warm-started from the previous offset's), then the
  //    alignment at the best offset solved to convergence.
  const auto pairsAt = [&](std::int64_t off, std::vector<core::Se3>& E, std::vector<core::Se3>& R) {
    E.clear();
    R.clear();
    for (const Sample& e : est) {
      core::Se3 rp;
      if (e.valid && poseAt(ref, e.tUs + off, 100'000, rp, nullptr)) {
        E.push_back(e.pose);
        R.push_back(rp);
      }
    }
    return E.size() >= kMinAlignPairs;
  };
  std::vector<core::Se3> E, R;
  core::Se3 A, B;
  std::int64_t bestOff = lag0;
  double bestRmsd = 1e30;
  for (std::int64_t off = lag0 - 20'000; off <= lag0 + 20'000; off += 500) {
    if (!pairsAt(off, E, R)) continue;
    solveAB(E, R, A, B, 30);
    const Report r = score(est, ref, off, 100'000, A, B);
    if (r.overall.translationRmsdMm < bestRmsd) {
      bestRmsd = r.overall.translationRmsdMm;
      bestOff = off;
    }
  }
  if (!pairsAt(bestOff, E, R)) {
    return core::makeError("alignment: fewer than " + std::to_string(kMinAlignPairs) +
                           " valid poses have a reference pose within 100 ms at any time offset "
                           "searched (the two do not overlap in time?)");
  }
  solveAB(E, R, A, B, 400);
  best = score(est, ref, bestOff, 100'000, A, B);
  best.alignment = {true, static_cast<double>(bestOff) / 1000.0, A, B};
  // The head-frame offset alone (A = identity, B in closed form): when the two share the reference
  // frame (a model whose head frame is off) the alternating fit of both can settle where trading
  // rotation between A and B costs translation. (Its translation is never worse than no
  // alignment's; the identity stays a candidate below for the rotation.)
  core::Se3 headOnly;
  solveB(E, R, core::Se3(), headOnly);
  Report head = score(est, ref, bestOff, 100'000, core::Se3(), headOnly);
  // Candidates are compared on both axes, a rotation counted as the arc it sweeps at 100 mm (a
  // head's radius): a lower translation bought with a larger rotation is no better alignment.
  const auto cost = [](const Report& r) {
    const double arc = r.overall.rotationRmsdDeg * std::numbers::pi / 180.0 * 100.0;
    return r.overall.translationRmsdMm * r.overall.translationRmsdMm + arc * arc;
  };
  if (head.overall.valid == best.overall.valid && cost(head) < cost(best)) {
    head.alignment = {true, static_cast<double>(bestOff) / 1000.0, core::Se3(), headOnly};
    best = head;
  }
  // The alignment minimises the trajectory difference: when the references already share a frame
  // (identity transforms) and that is closer than the fitted pair (noisy estimates can pull the
  // alternating fit away), the identity is the minimum.
  Report identity = score(est, ref, bestOff, 100'000, core::Se3(), core::Se3());
  if (identity.overall.valid == best.overall.valid && cost(identity) < cost(best)) {
    identity.alignment = {true, static_cast<double>(bestOff) / 1000.0, core::Se3(), core::Se3()};
    return identity;
  }
  return best;
}

}  // namespace nasion::eval
