#include "nasion/tracking/core/Lie.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "nasion/tracking/testing/JacobianCheck.hpp"

namespace nasion::core {
namespace {

using test::matricesNear;
using test::numericJacobian;
using test::posesNear;
using test::randomRotationVector;
using test::randomSe3;

constexpr int kTrials = 500;
// Angles that exercise every small-angle branch of the series expansions and the general case.
constexpr double kAngles[] = {0.0,  1e-9, 1e-6, 1e-3, 0.03, 0.05, 0.085, 0.095,
                              0.12, 0.14, 0.5,  1.0,  2.0,  3.0,  3.1};

Vec6 randomTangent(double angle, double maxRhoMm = 500.0) {
  Vec6 xi;
  xi << test::randomUnitVector() * test::uniform(0, maxRhoMm), test::randomUnitVector() * angle;
  return xi;
}

TEST(So3, HatVeeAndCrossProduct) {
  const Vec3 w(0.3, -1.2, 2.5);
  const Vec3 v(-4.0, 0.5, 1.5);
  EXPECT_TRUE(matricesNear(hat(w) * v, w.cross(v), 1e-15));
  EXPECT_TRUE(matricesNear(vee(hat(w)), w, 0.0));
}

TEST(So3, ExpMatchesAngleAxis) {
  for (int i = 0; i < kTrials; ++i) {
    const Vec3 phi = randomRotationVector();
    const Eigen::AngleAxisd aa(phi.norm(), phi.normalized());
    EXPECT_TRUE(matricesNear(matrixFromQuaternion(expSo3(phi)), aa.toRotationMatrix(), 1e-14));
  }
}

TEST(So3, LogInvertsExp) {
  for (double angle : kAngles) {
    for (int i = 0; i < 50; ++i) {
      const Vec3 phi = test::randomUnitVector() * angle;
      EXPECT_TRUE(matricesNear(logSo3(expSo3(phi)), phi, 1e-13)) << "angle " << angle;
    }
  }
}

TEST(So3, LogNearPiAndForNegatedQuaternion) {
  const Vec3 axis = Vec3(1, 2, 3).normalized();
  const Quat q = expSo3(axis * (M_PI - 1e-9));
  EXPECT_NEAR(logSo3(q).norm(), M_PI - 1e-9, 1e-12);
  Quat neg = q;
  neg.coeffs() = -neg.coeffs();
  EXPECT_TRUE(posesNear(Se3(neg, Vec3::Zero()), Se3(q, Vec3::Zero()), 0, 1e-12));
  EXPECT_LE(logSo3(neg).norm(), M_PI + 1e-12);
}

TEST(So3, QuaternionMatrixRoundTrip) {
  for (int i = 0; i < kTrials; ++i) {
    const Quat q = expSo3(randomRotationVector());
    const Quat back = quaternionFromMatrix(matrixFromQuaternion(q));
    EXPECT_NEAR(std::abs(q.dot(back)), 1.0, 1e-14);
  }
}

TEST(So3, QuaternionFromNoisyMatrixIsNearestRotation) {
  const Quat q = expSo3(Vec3(0.2, -0.4, 0.9));
  Mat3 R = matrixFromQuaternion(q);
  R(0, 1) += 1e-7;  // float32-like noise, as in calibration files
  R(2, 0) -= 2e-7;
  const Quat back = quaternionFromMatrix(R);
  EXPECT_NEAR(back.norm(), 1.0, 1e-15);
  EXPECT_LT(logSo3(q.conjugate() * back).norm(), 1e-6);
  EXPECT_LT(orthonormalityError(matrixFromQuaternion(back)), 1e-15);
}

TEST(So3, OrthonormalityErrorRejectsReflections) {
  Mat3 M = Mat3::Identity();
  EXPECT_EQ(orthonormalityError(M), 0.0);
  M(2, 2) = -1.0;
  EXPECT_TRUE(std::isinf(orthonormalityError(M)));
}

TEST(So3, JacobiansMatchNumerical) {
  for (double angle : kAngles) {
    if (angle > 3.0) continue;  // J_l^-1 is singular at pi; keep a margin for differences
    for (int i = 0; i < 20; ++i) {
      const Vec3 phi = test::randomUnitVector() * angle;
      Mat3 Jexp;
      const Quat q = expSo3(phi, &Jexp);
      const auto numExp = numericJacobian<3, 3>(
          [&](const Vec3& d) { return logSo3(expSo3(phi + d) * q.conjugate()); });
      EXPECT_TRUE(matricesNear(Jexp, numExp, 1e-7)) << "exp, angle " << angle;

      Mat3 Jlog;
      const Vec3 l = logSo3(q, &Jlog);
      const auto numLog =
          numericJacobian<3, 3>([&](const Vec3& d) { return Vec3(logSo3(expSo3(d) * q) - l); });
      EXPECT_TRUE(matricesNear(Jlog, numLog, 1e-7)) << "log, angle " << angle;
      EXPECT_TRUE(
          matricesNear(leftJacobianSo3(phi) * leftJacobianInvSo3(phi), Mat3::Identity(), 1e-12));
    }
  }
}

TEST(Se3, ExpOfLogIsIdentityMap) {
  for (int i = 0; i < kTrials; ++i) {
    const Se3 T = randomSe3();
    EXPECT_TRUE(posesNear(Se3::exp(T.log()), T, 1e-10, 1e-13));
  }
  for (double angle : kAngles) {
    const Se3 T = Se3::exp(randomTangent(angle));
    EXPECT_TRUE(posesNear(Se3::exp(T.log()), T, 1e-10, 1e-13)) << "angle " << angle;
  }
}

TEST(Se3, LogOfExpIsIdentityMap) {
  for (double angle : kAngles) {
    for (int i = 0; i < 20; ++i) {
      const Vec6 xi = randomTangent(angle);
      EXPECT_TRUE(matricesNear(Se3::exp(xi).log(), xi, 1e-11)) << "angle " << angle;
    }
  }
}

TEST(Se3, TimesInverseIsIdentity) {
  for (int i = 0; i < kTrials; ++i) {
    const Se3 T = randomSe3();
    EXPECT_TRUE(posesNear(T * T.inverse(), Se3::identity(), 1e-10, 1e-14));
    EXPECT_TRUE(posesNear(T.inverse() * T, Se3::identity(), 1e-10, 1e-14));
    EXPECT_TRUE(matricesNear(T.inverse().matrix(), T.matrix().inverse(), 1e-10));
  }
}

TEST(Se3, CompositionMatchesMatricesAndIsAssociative) {
  for (int i = 0; i < kTrials; ++i) {
    const Se3 a = randomSe3(), b = randomSe3(), c = randomSe3();
    EXPECT_TRUE(matricesNear((a * b).matrix(), a.matrix() * b.matrix(), 1e-12));
    EXPECT_TRUE(posesNear((a * b) * c, a * (b * c), 1e-9, 1e-13));
    const Vec3 p = test::randomUnitVector() * 300.0;
    const Eigen::Vector4d ph(p.x(), p.y(), p.z(), 1.0);
    EXPECT_TRUE(matricesNear(a * p, (a.matrix() * ph).head<3>(), 1e-12));
  }
}

TEST(Se3, ConventionATbMapsFromBIntoA) {
  // ref_T_sub: the subordinate camera sits 355 mm to the right (+x) of the reference camera.
  const Se3 ref_T_sub(Quat::Identity(), Vec3(355.0, 0.0, 0.0));
  const Vec3 originOfSubInRef = ref_T_sub * Vec3::Zero();
  EXPECT_TRUE(matricesNear(originOfSubInRef, Vec3(355.0, 0.0, 0.0), 0.0));
  // and composition reads right to left: ref_T_head = ref_T_sub * sub_T_head
  const Se3 sub_T_head(expSo3(Vec3(0, 0.3, 0)), Vec3(-355.0, 0.0, 700.0));
  EXPECT_TRUE(matricesNear((ref_T_sub * sub_T_head) * Vec3::Zero(), Vec3(0, 0, 700.0), 1e-12));
}

TEST(Se3, AdjointConjugatesTangentVectors) {
  for (int i = 0; i < 100; ++i) {
    const Se3 T = randomSe3();
    const Vec6 xi = randomTangent(test::uniform(0, 3.0));
    EXPECT_TRUE(posesNear(T * Se3::exp(xi) * T.inverse(), Se3::exp(T.adjoint() * xi), 1e-8, 1e-12));
  }
}

TEST(Se3, JacobiansMatchNumerical) {
  for (double angle : kAngles) {
    if (angle > 3.0) continue;
    for (int i = 0; i < 10; ++i) {
      const Vec6 xi = randomTangent(angle);
      Mat6 Jexp;
      const Se3 E = Se3::exp(xi, &Jexp);
      const auto numExp =
          numericJacobian<6, 6>([&](const Vec6& d) { return Se3::exp(xi + d).minus(E); });
      EXPECT_TRUE(matricesNear(Jexp, numExp, 1e-6)) << "exp, angle " << angle;

      Mat6 Jlog;
      const Vec6 l = E.log(&Jlog);
      const auto numLog =
          numericJacobian<6, 6>([&](const Vec6& d) { return Vec6(E.plus(d).log() - l); });
      EXPECT_TRUE(matricesNear(Jlog, numLog, 1e-6)) << "log, angle " << angle;
      EXPECT_TRUE(
          matricesNear(leftJacobianSe3(xi) * leftJacobianInvSe3(xi), Mat6::Identity(), 1e-10));
    }
  }
}

TEST(Se3, GroupOperationJacobiansMatchNumerical) {
  for (int i = 0; i < 100; ++i) {
    const Se3 a = randomSe3(), b = randomSe3();
    Mat6 Ja, Jb, Ji;
    const Se3 ab = Se3::compose(a, b, &Ja, &Jb);
    EXPECT_TRUE(matricesNear(
        Ja, numericJacobian<6, 6>([&](const Vec6& d) { return (a.plus(d) * b).minus(ab); }), 1e-6));
    EXPECT_TRUE(matricesNear(
        Jb, numericJacobian<6, 6>([&](const Vec6& d) { return (a * b.plus(d)).minus(ab); }), 1e-6));

    const Se3 ai = a.inverse(&Ji);
    EXPECT_TRUE(matricesNear(
        Ji, numericJacobian<6, 6>([&](const Vec6& d) { return a.plus(d).inverse().minus(ai); }),
        1e-6));

    const Vec3 p = test::randomUnitVector() * 200.0;
    Mat36 JT;
    Mat3 Jp;
    const Vec3 ap = a.act(p, &JT, &Jp);
    EXPECT_TRUE(matricesNear(
        JT, numericJacobian<3, 6>([&](const Vec6& d) { return Vec3(a.plus(d) * p - ap); }), 1e-6));
    EXPECT_TRUE(matricesNear(
        Jp, numericJacobian<3, 3>([&](const Vec3& d) { return Vec3(a * (p + d) - ap); }), 1e-7));
  }
}

}  // namespace
}  // namespace nasion::core
