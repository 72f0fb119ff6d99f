#include "nasion/tracking/core/Interpolation.hpp"

#include <Eigen/Eigenvalues>

namespace nasion::core {

Quat slerp(const Quat& qa, const Quat& qb, double alpha) noexcept {
  Quat d = qa.conjugate() * qb;
  if (d.w() < 0.0) d.coeffs() = -d.coeffs();  // shortest arc
  return (qa * expSo3(alpha * logSo3(d))).normalized();
}

std::optional<Se3> interpolatePose(const TimedPose& a, const TimedPose& b, std::int64_t tUs,
                                   std::int64_t maxExtrapolationUs) noexcept {
  if (b.tUs <= a.tUs) return std::nullopt;
  if (tUs < a.tUs - maxExtrapolationUs || tUs > b.tUs + maxExtrapolationUs) return std::nullopt;
  const double alpha = static_cast<double>(tUs - a.tUs) / static_cast<double>(b.tUs - a.tUs);
  const Vec3 t = a.pose.translation() + alpha * (b.pose.translation() - a.pose.translation());
  return Se3(slerp(a.pose.rotation(), b.pose.rotation(), alpha), t);
}

std::optional<Quat> averageRotations(std::span<const Quat> q,
                                     std::span<const double> weights) noexcept {
  if (q.empty() || q.size() != weights.size()) return std::nullopt;
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  double sum = 0.0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (!(weights[i] >= 0.0)) return std::nullopt;
    const Eigen::Vector4d v = q[i].normalized().coeffs();
    M += weights[i] * v * v.transpose();
    sum += weights[i];
  }
  if (!(sum > 0.0)) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  const Eigen::Vector4d v = es.eigenvectors().col(3);  // eigenvalues ascend
  Quat out(v(3), v(0), v(1), v(2));                    // coeffs() order is x, y, z, w
  if (out.w() < 0.0) out.coeffs() = -out.coeffs();
  return out.normalized();
}

}  // namespace nasion::core
