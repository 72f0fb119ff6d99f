// The depth term: point-to-plane residuals of the PHM's face against the depth images, with
// projective association (each PHM point looks up the depth pixel it projects to), as Open3D's
// TransformationEstimationPointToPlane over a correspondence set, but the correspondences are
// found in the image rather than through a KD-tree (as accurate, 5-7x faster, allocation-free:
// tests/bench/bench_icp). Pure; every buffer is sized at construction.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "nasion/tracking/core/GaussNewton.hpp"
#include "nasion/tracking/core/View.hpp"
#include "nasion/tracking/phm/Phm.hpp"

namespace nasion::depth {

using core::Se3;
using core::Vec3;
using core::View;

// One frame's depth images, one per depth camera of the rig (that camera's size, row-major, the
// distance along the optical axis in mm as the Azure Kinect writes it, 0 = no reading); nullptr
// for a camera that gave none.
struct DepthImages {
  const std::uint16_t* image[2] = {nullptr, nullptr};
  bool any() const noexcept { return image[0] != nullptr || image[1] != nullptr; }
};

struct PointToPlaneConfig {
  std::size_t maxPoints = 1500;  // PHM face points used per depth camera
  double sigmaMm = 1.5;          // point-to-plane noise: each residual weighs 1 / sigma^2
  double huberMm = 3.0;
  // Association distance (mm between the PHM point and the depth point): gateMm for the first
  // two iterations, half for the next two, a quarter after (15 -> 7.5 -> 3.75 mm by default):
  // wide to converge, tight at the end so points the depth camera cannot see (nostrils, eye
  // sockets, behind the nose) do not pull the pose.
  double gateMm = 15.0;
  double gateAt(int iteration) const noexcept {
    return iteration < 2 ? gateMm : (iteration < 4 ? 0.5 * gateMm : 0.25 * gateMm);
  }
};

// One correspondence of the association, everything in S_ref.
struct Correspondence {
  Vec3 point;     // the PHM face point at the current pose
  Vec3 normal;    // its unit normal at the current pose
  Vec3 measured;  // the depth pixel's point, the depth bias removed: m0 - b u
  Vec3 ray;       // u: unit direction of that pixel's ray
};

// e = n . (p - m) (mm). J, if given, is de/d(rho, phi, b) with the pose's left perturbation
// p = Exp(delta) p and the depth bias b of m = m0 - b u: [n; p x n; n . u]. The normal is held at
// its current value (as point-to-plane ICP holds its target's normals): the rotation of n itself
// would add n x (p - m) to de/dphi, which vanishes as the offset p - m lines up with the normal.
inline double pointToPlaneResidual(const Correspondence& c, core::Vec7* J = nullptr) noexcept {
  if (J != nullptr) *J << c.normal, core::hat(c.point) * c.normal, c.normal.dot(c.ray);
  return c.normal.dot(c.point - c.measured);
}

// One Gauss-Newton step of a pose from the normal equations, applied on the left (the step in
// `step`). False, with the reason in `failed`, when there are too few residuals for six
// parameters or the system is singular.
inline bool stepPose(const core::NormalEquations& ne, Se3& pose, core::Vec7& step,
                     core::SolveStatus& failed) noexcept {
  if (ne.residuals < 6) {
    failed = core::SolveStatus::TooFewResiduals;
    return false;
  }
  if (!core::gaussNewtonStep(ne, false, step)) {
    failed = core::SolveStatus::SingularSystem;
    return false;
  }
  pose = Se3::exp(step.head<6>()) * pose;
  return true;
}

// What one pass of the term found.
struct PointToPlaneStats {
  int facing = 0;            // PHM points facing a camera that project into its image
  int associated = 0;        // of those, the points that found a depth reading
  int inliers = 0;           // of those, within the association gate: the residuals used
  double sumSquaresMm2 = 0;  // their squared residuals, unweighted
  double rmsMm() const noexcept { return inliers > 0 ? std::sqrt(sumSquaresMm2 / inliers) : -1; }
  double inlierFraction() const noexcept {
    return associated > 0 ? static_cast<double>(inliers) / associated : 0;
  }
  // The share of the face the depth cameras can see that they measured: low when the face is
  // nearer than their operating range (NFOV unbinned reads nothing under 500 mm) or they are
  // blinded, whatever the pose.
  double coverage() const noexcept {
    return facing > 0 ? static_cast<double>(associated) / facing : 0;
  }
};

class PointToPlaneTerm {
 public:
  // Copies the PHM's face (the vertices its face mask marks, evenly subsampled to
  // config.maxPoints) and computes each depth camera's unprojection rays. Allocates only here.
  PointToPlaneTerm(const phm::HeadModel& phm, const View depthViews[2],
                   const PointToPlaneConfig& config);

  // Adds the Huber-weighted residuals of the face at ref_T_head against the depth images to ne
  // (rows rho, phi and the depth bias), for the points that face a camera, project into its
  // image onto a depth reading and lie within gateMm of it. biasMm is removed from each reading
  // along its ray (time of flight reads long on skin).
  void accumulate(const DepthImages& depth, const Se3& ref_T_head, double biasMm, double gateMm,
                  core::NormalEquations& ne, PointToPlaneStats& stats) const noexcept;

  const PointToPlaneConfig& config() const noexcept { return m_config; }
  // The face points and normals (S_head) and each depth camera's unprojection rays at z = 1
  // (per pixel, zero where there is none).
  std::span<const Vec3> facePoints() const noexcept { return m_points; }
  std::span<const Vec3> faceNormals() const noexcept { return m_normals; }
  std::span<const Eigen::Vector3f> rays(int camera) const noexcept { return m_rays[camera]; }
  const View& view(int camera) const noexcept { return m_views[camera]; }

 private:
  PointToPlaneConfig m_config;
  View m_views[2];
  std::vector<Vec3> m_points, m_normals;  // PHM face, subsampled, S_head
  std::vector<Eigen::Vector3f> m_rays[2];
};

}  // namespace nasion::depth
