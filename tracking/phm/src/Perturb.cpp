#include "nasion/tracking/phm/Perturb.hpp"

#include <cmath>
#include <numbers>
#include <vector>

#include "nasion/tracking/core/Random.hpp"

namespace nasion::phm {

HeadModel perturbShape(const HeadModel& m, double rmsMm, std::uint64_t seed, RigidPart* removed) {
  HeadModel p = m;
  if (m.vertices.empty() || m.normals.size() != m.vertices.size()) return p;
  core::SplitMix64 rng{seed};
  struct Bump {
    Eigen::Vector3d c;
    double a;
  };
  std::vector<Bump> bumps;
  for (int k = 0; k < 16; ++k) {
    const std::size_t i =
        static_cast<std::size_t>(rng.uniform() * static_cast<double>(m.vertices.size())) %
        m.vertices.size();
    bumps.push_back({m.vertices[i].cast<double>(), 2.0 * rng.uniform() - 1.0});
  }
  const auto field = [&](const Eigen::Vector3d& x) {
    double v = 0;
    for (const Bump& b : bumps) v += b.a * std::exp(-(x - b.c).squaredNorm() / (2 * 25.0 * 25.0));
    return v;
  };
  const auto nearest = [&](const Eigen::Vector3d& x) {
    std::size_t best = 0;
    double bd = 1e300;
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
      const double d = (m.vertices[i].cast<double>() - x).squaredNorm();
      if (d < bd) {
        bd = d;
        best = i;
      }
    }
    return best;
  };
  const auto inFace = [&](std::size_t i) { return i < m.faceMask.size() && m.faceMask[i] != 0; };
  // The raw displacement at x: along the normal of the vertex under it.
  const auto bumpAt = [&](const Eigen::Vector3d& x, std::size_t vertex) -> Eigen::Vector3d {
    return m.normals[vertex].cast<double>() * field(x);
  };
  // The rigid motion u ~ t + w x p closest to the face's raw displacements (least squares).
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!inFace(i)) continue;
    const Eigen::Vector3d x = m.vertices[i].cast<double>();
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>().setIdentity();
    J.rightCols<3>() << 0, x.z(), -x.y(), -x.z(), 0, x.x(), x.y(), -x.x(), 0;  // w x p = -[p]x w
    A += J.transpose() * J;
    b += J.transpose() * bumpAt(x, i);
  }
  Eigen::Matrix<double, 6, 1> tw = Eigen::Matrix<double, 6, 1>::Zero();
  if (A.diagonal().minCoeff() > 0) tw = A.ldlt().solve(b);
  const auto shapeAt = [&](const Eigen::Vector3d& x, std::size_t vertex) -> Eigen::Vector3d {
    return bumpAt(x, vertex) - tw.head<3>() - tw.tail<3>().cross(x);
  };
  double se = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!inFace(i)) continue;
    se += shapeAt(m.vertices[i].cast<double>(), i).squaredNorm();
    ++n;
  }
  const double k = n > 0 && se > 0 ? rmsMm / std::sqrt(se / static_cast<double>(n)) : 0;
  if (removed) {
    removed->translationMm = k * tw.head<3>().norm();
    removed->rotationDeg = k * tw.tail<3>().norm() * 180.0 / std::numbers::pi;
  }
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    p.vertices[i] = m.vertices[i] + (k * shapeAt(m.vertices[i].cast<double>(), i)).cast<float>();
  const auto move = [&](core::Vec3& x) { x += k * shapeAt(x, nearest(x)); };
  for (auto& l : p.landmarks) move(l);
  for (auto& q : p.points) move(q.pMm);
  return p;
}

}  // namespace nasion::phm
