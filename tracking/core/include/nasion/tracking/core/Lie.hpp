// Rigid transforms on SO(3) and SE(3), with analytic Jacobians.
//
// Conventions (docs/architecture.md, section 3):
// - a_T_b maps a point expressed in frame b into frame a; composition reads right to left:
//   ref_T_head = ref_T_sub * sub_T_head.
// - Translations in millimetres, angles in radians.
// - Tangent vectors are xi = [rho; phi] (6x1): rho (mm) first, phi (rad) second. This is also the
//   order of ROS covariances (x, y, z, rot x, rot y, rot z).
// - Perturbations are on the LEFT, in the destination frame a of a_T_b:
//     T = Exp(delta) * T_hat,   delta ~ N(0, Sigma),   Sigma 6x6 in the order above.
//   A 6x6 covariance attached to ref_T_head therefore lives in S_ref.
// - Jacobians follow the left convention everywhere:
//     f: G -> G   f(Exp(d) X) = Exp(J d) f(X)
//     f: G -> R^n f(Exp(d) X) = f(X) + J d
//     f: R^n -> G f(x + d)    = Exp(J d) f(x)
//   Formulas from T. Barfoot, "State Estimation for Robotics" (2017), sections 7.1.3-7.1.5
//   (eqs. 7.37, 7.45, 7.83-7.86); layout of optional Jacobian out-parameters as in manif.
// All functions are header-light, allocation-free and noexcept.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace nasion::core {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat36 = Eigen::Matrix<double, 3, 6>;
using Quat = Eigen::Quaterniond;

// ---- SO(3) -------------------------------------------------------------------------------

// [w]x: the skew-symmetric matrix with hat(w) * v = w x v.
Mat3 hat(const Vec3& w) noexcept;
Vec3 vee(const Mat3& W) noexcept;

// Exp: so(3) -> SO(3) (Rodrigues). J, if given, is the left Jacobian J_l(phi).
Quat expSo3(const Vec3& phi, Mat3* J = nullptr) noexcept;
// Log: SO(3) -> so(3), |phi| in [0, pi]. J, if given, is J_l(phi)^-1.
Vec3 logSo3(const Quat& q, Mat3* J = nullptr) noexcept;
// Left Jacobian of SO(3) and its inverse (Barfoot eqs. 7.77a, 7.79).
Mat3 leftJacobianSo3(const Vec3& phi) noexcept;
Mat3 leftJacobianInvSo3(const Vec3& phi) noexcept;

// Quaternion <-> rotation matrix. The matrix is projected onto SO(3) (via the nearest unit
// quaternion), so slightly non-orthonormal input (e.g. float32 from a file) is accepted.
Quat quaternionFromMatrix(const Mat3& R) noexcept;
Mat3 matrixFromQuaternion(const Quat& q) noexcept;
// Distance of R from SO(3): max |R^T R - I| entry; with det(R) check folded in (returns a large
// value when det(R) <= 0).
double orthonormalityError(const Mat3& R) noexcept;

// ---- SE(3) -------------------------------------------------------------------------------

class Se3 {
 public:
  Se3() noexcept : m_q(Quat::Identity()), m_t(Vec3::Zero()) {}
  // q is normalised here.
  Se3(const Quat& q, const Vec3& tMm) noexcept : m_q(q.normalized()), m_t(tMm) {}
  Se3(const Mat3& R, const Vec3& tMm) noexcept : m_q(quaternionFromMatrix(R)), m_t(tMm) {}

  static Se3 identity() noexcept { return {}; }
  // Exp: se(3) -> SE(3). J, if given, is the 6x6 left Jacobian of SE(3).
  static Se3 exp(const Vec6& xi, Mat6* J = nullptr) noexcept;
  static Se3 fromMatrix(const Mat4& M) noexcept;

  // Log: SE(3) -> se(3). J, if given, is the inverse left Jacobian at the result.
  Vec6 log(Mat6* J = nullptr) const noexcept;

  const Quat& rotation() const noexcept { return m_q; }
  Mat3 rotationMatrix() const noexcept { return matrixFromQuaternion(m_q); }
  const Vec3& translation() const noexcept { return m_t; }
  Mat4 matrix() const noexcept;

  // Inverse. J, if given: d(T^-1)/dT = -Ad(T^-1).
  Se3 inverse(Mat6* J = nullptr) const noexcept;
  // Composition a*b. Ja = I, Jb = Ad(a).
  static Se3 compose(const Se3& a, const Se3& b, Mat6* Ja = nullptr, Mat6* Jb = nullptr) noexcept;
  Se3 operator*(const Se3& b) const noexcept { return compose(*this, b); }

  // Maps a point of frame b into frame a. JT (3x6) wrt the left perturbation of T, Jp (3x3) wrt p.
  Vec3 act(const Vec3& p, Mat36* JT = nullptr, Mat3* Jp = nullptr) const noexcept;
  Vec3 operator*(const Vec3& p) const noexcept { return m_q * p + m_t; }

  // Adjoint: Exp(Ad(T) xi) = T Exp(xi) T^-1.
  Mat6 adjoint() const noexcept;

  // Left plus / minus: plus(d) = Exp(d) * T;  minus(other) = Log(T * other^-1).
  Se3 plus(const Vec6& d) const noexcept { return exp(d) * *this; }
  Vec6 minus(const Se3& other) const noexcept { return (*this * other.inverse()).log(); }

 private:
  Quat m_q;
  Vec3 m_t;
};

// Left Jacobian of SE(3) (Barfoot eq. 7.85) and its inverse.
Mat6 leftJacobianSe3(const Vec6& xi) noexcept;
Mat6 leftJacobianInvSe3(const Vec6& xi) noexcept;

}  // namespace nasion::core
