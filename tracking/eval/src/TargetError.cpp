#include "nasion/tracking/eval/TargetError.hpp"

#include <algorithm>
#include <cmath>

#include "nasion/tracking/core/Interpolation.hpp"

namespace nasion::eval {

namespace {

// The truth at t by slerp between valid neighbours at most maxGapUs apart (as compare()).
bool truthAt(const std::vector<Sample>& ref, std::int64_t t, std::int64_t maxGapUs,
             core::Se3& out) {
  const auto it = std::lower_bound(ref.begin(), ref.end(), t,
                                   [](const Sample& s, std::int64_t v) { return s.tUs < v; });
  if (it != ref.end() && it->tUs == t) {
    out = it->pose;
    return it->valid;
  }
  if (it == ref.end() || it == ref.begin()) return false;
  const Sample &a = *(it - 1), &b = *it;
  if (!a.valid || !b.valid || b.tUs - a.tUs > maxGapUs) return false;
  const double f = static_cast<double>(t - a.tUs) / static_cast<double>(b.tUs - a.tUs);
  out = core::Se3(core::slerp(a.pose.rotation(), b.pose.rotation(), f),
                  a.pose.translation() * (1 - f) + b.pose.translation() * f);
  return true;
}

}  // namespace

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.count = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  const auto rank = [&](double q) {
    const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::clamp<std::size_t>(k, 1, v.size()) - 1];
  };
  p.medianMm = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  p.p95Mm = rank(0.95);
  p.maxMm = v.back();
  return p;
}

TargetReport targetError(const std::vector<Sample>& est, const std::vector<Sample>& truth,
                         const core::Se3& head_T_model, std::span<const Target> targets,
                         std::int64_t toleranceUs) {
  TargetReport r;
  std::vector<double> all;
  std::vector<std::vector<double>> per(targets.size());
  const core::Se3 model_T_head = head_T_model.inverse();
  for (const Sample& e : est) {
    if (!e.valid) continue;
    core::Se3 ref_T_head;
    if (!truthAt(truth, e.tUs, toleranceUs, ref_T_head)) continue;
    ++r.frames;
    const core::Se3 box_T_head = e.pose * model_T_head;
    double worst = 0;
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const double d = (box_T_head * targets[k].pHeadMm - ref_T_head * targets[k].pHeadMm).norm();
      per[k].push_back(d);
      all.push_back(d);
      worst = std::max(worst, d);
    }
    if (worst > 5.0) ++r.framesOver5Mm;
  }
  r.all = percentiles(all);
  for (std::size_t k = 0; k < targets.size(); ++k) {
    r.perTarget.push_back(percentiles(per[k]));
    r.names.push_back(targets[k].name);
  }
  return r;
}

}  // namespace nasion::eval
