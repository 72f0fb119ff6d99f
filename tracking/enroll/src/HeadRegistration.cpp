#include "nasion/tracking/enroll/HeadRegistration.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

namespace nasion::enroll {

core::Expected<core::Se3> fitRigid(std::span<const core::Vec3> src,
                                   std::span<const core::Vec3> dst) {
  if (src.size() != dst.size() || src.size() < 3)
    return core::makeError("rigid fit: needs 3 or more corresponding points");
  core::Vec3 ms = core::Vec3::Zero(), md = core::Vec3::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    ms += src[i];
    md += dst[i];
  }
  ms /= static_cast<double>(src.size());
  md /= static_cast<double>(src.size());
  core::Mat3 H = core::Mat3::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) H += (src[i] - ms) * (dst[i] - md).transpose();
  const Eigen::JacobiSVD<core::Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  core::Mat3 D = core::Mat3::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  const core::Mat3 R = svd.matrixV() * D * svd.matrixU().transpose();
  const core::Quat q(R);
  return core::Se3(q, md - R * ms);
}

IcpResult icpPointToPlane(std::span<const core::Vec3> source, const Surface& target,
                          const core::Se3& start, const IcpCriteria& c) {
  IcpResult r;
  r.target_T_source = start;
  for (int it = 0; it < c.maxIterations; ++it) {
    const double f = c.maxIterations > 1 ? std::min(1.0, 2.0 * it / (c.maxIterations - 1)) : 1.0;
    const double maxD = c.maxDistanceMm + (c.finalDistanceMm - c.maxDistanceMm) * f;
    core::Mat6 A = core::Mat6::Zero();
    core::Vec6 b = core::Vec6::Zero();
    std::size_t inliers = 0;
    double sse = 0;
    for (const core::Vec3& s : source) {
      const core::Vec3 p = r.target_T_source * s;
      core::Vec3 q, n;
      if (!target.closest(p, maxD, q, n)) continue;
      // r = n.(p + w x p + t - q): d r / d(t, w) = (n, p x n) (left perturbation, Se3::plus).
      const double res = n.dot(p - q);
      core::Vec6 J;
      J << n, p.cross(n);
      A += J * J.transpose();
      b += J * res;
      sse += res * res;
      ++inliers;
    }
    r.iterations = it + 1;
    r.inlierFraction =
        source.empty() ? 0 : static_cast<double>(inliers) / static_cast<double>(source.size());
    if (inliers < 6) {
      r.status = IcpStatus::TooFewPoints;
      return r;
    }
    r.rmsMm = std::sqrt(sse / static_cast<double>(inliers));
    const Eigen::LDLT<core::Mat6> ldlt(A + 1e-9 * core::Mat6::Identity());
    const core::Vec6 d = -ldlt.solve(b);
    r.target_T_source = r.target_T_source.plus(d);
    if (f >= 1.0 && d.head<3>().norm() / 100.0 + d.tail<3>().norm() < c.relativeChange) {
      r.status = IcpStatus::Converged;
      return r;
    }
  }
  r.status = IcpStatus::MaxIterations;
  return r;
}

Surface surfaceOf(const phm::HeadModel& model) {
  return Surface(model.vertices, model.triangles);
}

core::Expected<HeadRegistration> registerModelToHead(const phm::HeadModel& model,
                                                     const phm::HeadModel& head,
                                                     const Surface& headSurface,
                                                     const IcpCriteria& criteria) {
  std::vector<core::Vec3> src, dst;
  for (const char* name : {"nasion", "lpa", "rpa"}) {
    const phm::NamedPoint* a = model.find(name);
    const phm::NamedPoint* b = head.find(name);
    if (!a || !b) return core::makeError(std::string("registration: no point '") + name + "'");
    src.push_back(a->pMm);
    dst.push_back(b->pMm);
  }
  for (std::size_t i = 0; i < phm::kLandmarkCount; ++i) {
    src.push_back(model.landmarks[i]);
    dst.push_back(head.landmarks[i]);
  }
  auto rigid = fitRigid(src, dst);
  if (!rigid.ok()) return rigid.error();
  HeadRegistration reg;
  reg.head_T_model_landmarks = *rigid;
  double sse = 0;
  for (std::size_t i = 0; i < src.size(); ++i) sse += (*rigid * src[i] - dst[i]).squaredNorm();
  reg.landmarkRmsMm = std::sqrt(sse / static_cast<double>(src.size()));
  std::vector<core::Vec3> face;
  for (std::size_t i = 0; i < model.vertices.size(); ++i) {
    if (i < model.faceMask.size() && model.faceMask[i])
      face.push_back(model.vertices[i].cast<double>());
  }
  reg.icp = icpPointToPlane(face, headSurface, *rigid, criteria);
  if (reg.icp.status == IcpStatus::TooFewPoints)
    return core::makeError("registration: the model's face found too few points on the head");
  reg.head_T_model = reg.icp.target_T_source;
  return reg;
}

}  // namespace nasion::enroll
