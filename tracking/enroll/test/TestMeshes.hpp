// Meshes with known geometry for the enroll tests: an icosphere and a head-like ellipsoid with a
// nose, both counter-clockwise seen from outside.
#pragma once

#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "nasion/tracking/enroll/Surface.hpp"

namespace nasion::enroll::test {

struct Mesh {
  std::vector<Eigen::Vector3f> v;
  std::vector<Triangle> t;
};

// Unit icosphere subdivided `levels` times, then every vertex mapped through f(unit direction).
template <class F>
Mesh icosphere(int levels, F&& f) {
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> u = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0},
                                    {0, -1, p}, {0, 1, p}, {0, -1, -p}, {0, 1, -p},
                                    {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  for (auto& x : u) x.normalize();
  std::vector<Triangle> t = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                             {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                             {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                             {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    const auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      u.push_back((u[a] + u[b]).normalized());
      const auto id = static_cast<std::uint32_t>(u.size() - 1);
      mid[key] = id;
      return id;
    };
    std::vector<Triangle> next;
    for (const Triangle& tr : t) {
      const std::uint32_t a = midpoint(tr[0], tr[1]), b = midpoint(tr[1], tr[2]),
                          c = midpoint(tr[2], tr[0]);
      next.push_back({tr[0], a, c});
      next.push_back({tr[1], b, a});
      next.push_back({tr[2], c, b});
      next.push_back({a, b, c});
    }
    t = std::move(next);
  }
  Mesh m;
  for (const auto& x : u) m.v.push_back(f(x).template cast<float>());
  m.t = std::move(t);
  return m;
}

// A head-like surface in RAS (mm): an ellipsoid (half-axes 75, 95, 85) with a nose (a Gaussian
// bump 20 mm high at the front, 8 mm below the equator) and a brow ridge.
inline Eigen::Vector3d headPoint(const Eigen::Vector3d& d) {
  Eigen::Vector3d p(75 * d.x(), 95 * d.y(), 85 * d.z());
  const double nose = 20.0 * std::exp(-(d.x() * d.x() + (d.z() + 0.1) * (d.z() + 0.1)) / 0.01) *
                      std::max(0.0, d.y());
  const double brow =
      6.0 * std::exp(-((d.z() - 0.25) * (d.z() - 0.25)) / 0.004) * std::max(0.0, d.y() - 0.5);
  return p + d * (nose + brow);
}

}  // namespace nasion::enroll::test
