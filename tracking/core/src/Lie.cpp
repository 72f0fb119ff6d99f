// SO(3)/SE(3) exp, log and Jacobians. Equation numbers refer to T. Barfoot, "State Estimation for
// Robotics" (Cambridge University Press, 2017). Small-angle branches use Taylor series whose
// thresholds balance truncation error against cancellation error (both below ~1e-12 relative).
#include "nasion/tracking/core/Lie.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <limits>

namespace nasion::core {

namespace {

// (1 - cos t) / t^2
double coeffA(double t) {
  const double t2 = t * t;
  if (t < 0.04) return 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
  return (1.0 - std::cos(t)) / t2;
}
// (t - sin t) / t^3
double coeffB(double t) {
  const double t2 = t * t;
  if (t < 0.04) return 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  return (t - std::sin(t)) / (t2 * t);
}
// 1/t^2 - (1 + cos t) / (2 t sin t)   (J_l^-1, eq. 7.79)
double coeffInv(double t) {
  const double t2 = t * t;
  if (t < 0.09) return 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  return 1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
}
// (t^2 + 2 cos t - 2) / (2 t^4)   (eq. 7.86)
double coeffQ2(double t) {
  const double t2 = t * t;
  if (t < 0.13) return 1.0 / 24.0 - t2 / 720.0 + t2 * t2 / 40320.0;
  return (t2 + 2.0 * std::cos(t) - 2.0) / (2.0 * t2 * t2);
}
// (2 t - 3 sin t + t cos t) / (2 t^5)   (eq. 7.86)
double coeffQ3(double t) {
  const double t2 = t * t;
  if (t < 0.13) return 1.0 / 120.0 - t2 / 2520.0 + t2 * t2 / 120960.0;
  return (2.0 * t - 3.0 * std::sin(t) + t * std::cos(t)) / (2.0 * t2 * t2 * t);
}

// Q(rho, phi), the off-diagonal block of the SE(3) left Jacobian (eq. 7.86).
Mat3 blockQ(const Vec3& rho, const Vec3& phi) {
  const double t = phi.norm();
  const Mat3 P = hat(phi);
  const Mat3 R = hat(rho);
  const Mat3 PR = P * R;
  const Mat3 RP = R * P;
  const Mat3 PRP = PR * P;
  return 0.5 * R + coeffB(t) * (PR + RP + PRP) + coeffQ2(t) * (P * PR + RP * P - 3.0 * PRP) +
         coeffQ3(t) * (PRP * P + P * PRP);
}

}  // namespace

Mat3 hat(const Vec3& w) noexcept {
  Mat3 W;
  W << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return W;
}

Vec3 vee(const Mat3& W) noexcept {
  return {W(2, 1), W(0, 2), W(1, 0)};
}

Mat3 leftJacobianSo3(const Vec3& phi) noexcept {
  const double t = phi.norm();
  const Mat3 P = hat(phi);
  return Mat3::Identity() + coeffA(t) * P + coeffB(t) * P * P;
}

Mat3 leftJacobianInvSo3(const Vec3& phi) noexcept {
  const double t = phi.norm();
  const Mat3 P = hat(phi);
  return Mat3::Identity() - 0.5 * P + coeffInv(t) * P * P;
}

Quat expSo3(const Vec3& phi, Mat3* J) noexcept {
  const double t = phi.norm();
  const double half = 0.5 * t;
  // sin(t/2) / t
  const double s = t < 1e-4 ? 0.5 - t * t / 48.0 : std::sin(half) / t;
  if (J != nullptr) *J = leftJacobianSo3(phi);
  return Quat(std::cos(half), s * phi.x(), s * phi.y(), s * phi.z());
}

Vec3 logSo3(const Quat& qIn, Mat3* J) noexcept {
  Quat q = qIn.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // q and -q are the same rotation
  const Vec3 v = q.vec();
  const double n = v.norm();
  const double w = q.w();
  // phi = (theta / n) v with theta = 2 atan2(n, w) in [0, pi].
  double k;
  if (n < 1e-10) {
    k = 2.0 / w * (1.0 - n * n / (3.0 * w * w));
  } else {
    k = 2.0 * std::atan2(n, w) / n;
  }
  const Vec3 phi = k * v;
  if (J != nullptr) *J = leftJacobianInvSo3(phi);
  return phi;
}

Quat quaternionFromMatrix(const Mat3& R) noexcept {
  // Nearest rotation in the Frobenius norm (polar decomposition by SVD), then its quaternion.
  const Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Mat3 Rn = svd.matrixU() * D * svd.matrixV().transpose();
  return Quat(Rn).normalized();
}

Mat3 matrixFromQuaternion(const Quat& q) noexcept {
  return q.normalized().toRotationMatrix();
}

double orthonormalityError(const Mat3& R) noexcept {
  if (!R.allFinite() || R.determinant() <= 0.0) return std::numeric_limits<double>::infinity();
  return (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
}

Mat6 leftJacobianSe3(const Vec6& xi) noexcept {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  const Mat3 J = leftJacobianSo3(phi);
  Mat6 out;
  out << J, blockQ(rho, phi), Mat3::Zero(), J;
  return out;
}

Mat6 leftJacobianInvSe3(const Vec6& xi) noexcept {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  const Mat3 Ji = leftJacobianInvSo3(phi);
  Mat6 out;
  out << Ji, -Ji * blockQ(rho, phi) * Ji, Mat3::Zero(), Ji;
  return out;
}

Se3 Se3::exp(const Vec6& xi, Mat6* J) noexcept {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  if (J != nullptr) *J = leftJacobianSe3(xi);
  return {expSo3(phi), leftJacobianSo3(phi) * rho};
}

Se3 Se3::fromMatrix(const Mat4& M) noexcept {
  return {Mat3(M.topLeftCorner<3, 3>()), Vec3(M.topRightCorner<3, 1>())};
}

Vec6 Se3::log(Mat6* J) const noexcept {
  const Vec3 phi = logSo3(m_q);
  Vec6 xi;
  xi << leftJacobianInvSo3(phi) * m_t, phi;
  if (J != nullptr) *J = leftJacobianInvSe3(xi);
  return xi;
}

Mat4 Se3::matrix() const noexcept {
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = rotationMatrix();
  M.topRightCorner<3, 1>() = m_t;
  return M;
}

Se3 Se3::inverse(Mat6* J) const noexcept {
  const Quat qi = m_q.conjugate();
  Se3 inv(qi, -(qi * m_t));
  if (J != nullptr) *J = -inv.adjoint();
  return inv;
}

Se3 Se3::compose(const Se3& a, const Se3& b, Mat6* Ja, Mat6* Jb) noexcept {
  if (Ja != nullptr) Ja->setIdentity();
  if (Jb != nullptr) *Jb = a.adjoint();
  return {a.m_q * b.m_q, a.m_q * b.m_t + a.m_t};
}

Vec3 Se3::act(const Vec3& p, Mat36* JT, Mat3* Jp) const noexcept {
  const Vec3 out = m_q * p + m_t;
  if (JT != nullptr) *JT << Mat3::Identity(), -hat(out);
  if (Jp != nullptr) *Jp = rotationMatrix();
  return out;
}

Mat6 Se3::adjoint() const noexcept {
  const Mat3 R = rotationMatrix();
  Mat6 A;
  A << R, hat(m_t) * R, Mat3::Zero(), R;
  return A;
}

}  // namespace nasion::core
