// SO(3) and the eq. (9) pose error: Exp/Log round trips (near 0 and near pi), hat/vee,
// quaternions, and the Jacobians against finite differences.
#include "amppi/lie/so3.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "amppi/lie/se3.hpp"

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// Rotation vectors with angles spread over [0, pi], with extra weight at the ends.
std::vector<Vector3d> test_rotation_vectors() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, kPi);
  std::vector<Vector3d> out;
  for (int i = 0; i < 500; ++i) out.push_back(u(rng) * random_unit(rng));
  for (double a : {0.0, 1e-12, 1e-8, 1e-5, 1e-3, 0.0999, 0.1, 0.1001, 0.5, 2.0, kPi - 0.1,
                   kPi - 1e-3, kPi - 1e-6, kPi - 1e-9, kPi}) {
    for (int i = 0; i < 10; ++i) out.push_back(a * random_unit(rng));
  }
  out.push_back(kPi * Vector3d::UnitX());
  out.push_back(kPi * Vector3d::UnitY());
  out.push_back(kPi * Vector3d::UnitZ());
  return out;
}

double max_abs(const Matrix3d& m) { return m.cwiseAbs().maxCoeff(); }

TEST(So3, VeeInvertsHat) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n;
  for (int i = 0; i < 100; ++i) {
    const Vector3d w(n(rng), n(rng), n(rng));
    EXPECT_EQ(amppi::so3::vee(amppi::so3::hat(w)), w);
    const Vector3d a(n(rng), n(rng), n(rng));
    EXPECT_NEAR((amppi::so3::hat(w) * a - w.cross(a)).norm(), 0.0, 1e-14);
    EXPECT_EQ(amppi::so3::hat(w).transpose(), -amppi::so3::hat(w));
  }
}

TEST(So3, ExpIsARotationAndMatchesEigenAngleAxis) {
  for (const Vector3d& phi : test_rotation_vectors()) {
    const Matrix3d r = amppi::so3::exp(phi);
    EXPECT_TRUE(amppi::so3::is_rotation(r, 1e-14)) << phi.transpose();
    const double angle = phi.norm();
    const Matrix3d expected = angle == 0.0
                                  ? Matrix3d::Identity()
                                  : Eigen::AngleAxisd(angle, phi / angle).toRotationMatrix();
    EXPECT_LT(max_abs(r - expected), 1e-15) << phi.transpose();
  }
}

TEST(So3, ExpOfLogIsIdentityOnSo3IncludingNearPi) {
  for (const Vector3d& phi : test_rotation_vectors()) {
    const Matrix3d r = amppi::so3::exp(phi);
    const Vector3d back = amppi::so3::log(r);
    EXPECT_LE(back.norm(), kPi + 1e-15);
    EXPECT_LT(max_abs(amppi::so3::exp(back) - r), 1e-14) << phi.transpose();
    // Below pi the rotation vector itself is recovered (at pi, +-axis are both right).
    if (phi.norm() < kPi - 1e-6) {
      EXPECT_LT((back - phi).norm(), 1e-9 * std::max(1.0, 1.0 / (kPi - phi.norm())))
          << phi.transpose();
    }
  }
}

TEST(So3, LogIsAccurateNearZeroAndNearPi) {
  // Relative accuracy of the angle near 0 and of the axis near pi, where naive formulas fail.
  const Vector3d axis = Vector3d(1.0, -2.0, 0.5).normalized();
  for (double a : {1e-10, 1e-7, 1e-4}) {
    const Vector3d phi = a * axis;
    EXPECT_LT((amppi::so3::log(amppi::so3::exp(phi)) - phi).norm(), 1e-15 * a) << a;
  }
  for (double d : {1e-3, 1e-6, 1e-8}) {
    const Vector3d phi = (kPi - d) * axis;
    const Vector3d back = amppi::so3::log(amppi::so3::exp(phi));
    EXPECT_NEAR(back.norm(), kPi - d, 1e-13) << d;
    EXPECT_LT((back.normalized() - axis).norm(), 1e-7) << d;
  }
}

TEST(So3, LogOfANearlyOrthonormalMatrixStaysFinite) {
  // Rounding can push (trace - 1) / 2 slightly below -1; the log must not produce NaN.
  Matrix3d r = amppi::so3::exp(kPi * Vector3d::UnitZ());
  r(0, 0) -= 1e-15;
  r(1, 1) -= 1e-15;
  EXPECT_TRUE(amppi::so3::log(r).allFinite());
}

TEST(So3, QuaternionRoundTrip) {
  for (const Vector3d& phi : test_rotation_vectors()) {
    const Matrix3d r = amppi::so3::exp(phi);
    const Eigen::Quaterniond q = amppi::so3::to_quaternion(r);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    EXPECT_GE(q.w(), 0.0);
    EXPECT_LT(max_abs(amppi::so3::from_quaternion(q) - r), 1e-14);
  }
  // A non-normalised quaternion is normalised.
  const Eigen::Quaterniond q(2.0, 0.0, 0.0, 2.0);
  EXPECT_LT(max_abs(amppi::so3::from_quaternion(q) - amppi::so3::exp(kPi / 2 * Vector3d::UnitZ())),
            1e-15);
}

TEST(So3, StepIsExactForAConstantBodyRate) {
  // Integrate dR/dt = R [w]_x (eq. 2) with many tiny RK4 steps and compare with one exact step.
  const Vector3d w(0.3, -1.2, 2.0);
  const Matrix3d r0 = amppi::so3::exp(Vector3d(0.2, 0.1, -0.4));
  const double dt = 0.5;
  Matrix3d r = r0;
  const int n = 2000;
  const double h = dt / n;
  const Matrix3d wx = amppi::so3::hat(w);
  for (int i = 0; i < n; ++i) {
    const Matrix3d k1 = r * wx;
    const Matrix3d k2 = (r + 0.5 * h * k1) * wx;
    const Matrix3d k3 = (r + 0.5 * h * k2) * wx;
    const Matrix3d k4 = (r + h * k3) * wx;
    r += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  EXPECT_LT(max_abs(amppi::so3::step(r0, w, dt) - r), 1e-12);
}

TEST(So3, RightJacobianMatchesFiniteDifferences) {
  // Exp(phi + d) = Exp(phi) Exp(J_r(phi) d): column i = Log(Exp(phi)^T Exp(phi + h e_i)) / h.
  const double h = 1e-6;
  for (const Vector3d& phi : test_rotation_vectors()) {
    if (phi.norm() > kPi - 1e-3) continue;  // keep phi + h e_i inside the Log's range
    Matrix3d fd;
    for (int i = 0; i < 3; ++i) {
      const Vector3d e = Vector3d::Unit(i) * h;
      fd.col(i) = (amppi::so3::log(amppi::so3::exp(phi).transpose() * amppi::so3::exp(phi + e)) -
                   amppi::so3::log(amppi::so3::exp(phi).transpose() * amppi::so3::exp(phi - e))) /
                  (2.0 * h);
    }
    EXPECT_LT(max_abs(amppi::so3::right_jacobian(phi) - fd), 1e-8) << phi.transpose();
    // Left Jacobian: Exp(phi + d) = Exp(J_l d) Exp(phi).
    Matrix3d fdl;
    for (int i = 0; i < 3; ++i) {
      const Vector3d e = Vector3d::Unit(i) * h;
      fdl.col(i) = (amppi::so3::log(amppi::so3::exp(phi + e) * amppi::so3::exp(phi).transpose()) -
                    amppi::so3::log(amppi::so3::exp(phi - e) * amppi::so3::exp(phi).transpose())) /
                   (2.0 * h);
    }
    EXPECT_LT(max_abs(amppi::so3::left_jacobian(phi) - fdl), 1e-8) << phi.transpose();
  }
}

TEST(So3, RightJacobianInverseMatchesFiniteDifferencesOfLog) {
  // Log(R Exp(d)) = Log(R) + J_r^{-1}(Log R) d.
  const double h = 1e-6;
  for (const Vector3d& phi : test_rotation_vectors()) {
    if (phi.norm() > kPi - 1e-3) continue;
    const Matrix3d r = amppi::so3::exp(phi);
    Matrix3d fd;
    for (int i = 0; i < 3; ++i) {
      const Vector3d e = Vector3d::Unit(i) * h;
      fd.col(i) =
          (amppi::so3::log(r * amppi::so3::exp(e)) - amppi::so3::log(r * amppi::so3::exp(-e))) /
          (2.0 * h);
    }
    EXPECT_LT(max_abs(amppi::so3::right_jacobian_inverse(phi) - fd), 1e-7) << phi.transpose();
    EXPECT_LT(max_abs(amppi::so3::right_jacobian_inverse(phi) * amppi::so3::right_jacobian(phi) -
                      Matrix3d::Identity()),
              1e-13)
        << phi.transpose();
  }
}

TEST(So3, SeriesBranchesJoinTheClosedFormsContinuously) {
  // The coefficients switch from Taylor series to closed forms at fixed angles; both sides agree.
  const Vector3d axis = Vector3d(0.3, 0.4, -0.5).normalized();
  for (double t : {0.1, 0.2, 0.5}) {
    const Vector3d below = std::nextafter(t, 0.0) * axis;
    const Vector3d above = std::nextafter(t, 1.0) * axis;
    EXPECT_LT(max_abs(amppi::so3::exp(below) - amppi::so3::exp(above)), 1e-15) << t;
    EXPECT_LT(max_abs(amppi::so3::right_jacobian(below) - amppi::so3::right_jacobian(above)), 1e-15)
        << t;
    EXPECT_LT(max_abs(amppi::so3::right_jacobian_inverse(below) -
                      amppi::so3::right_jacobian_inverse(above)),
              1e-14)
        << t;
  }
}

double ulps_apart(double a, double b) {
  if (a == b) return 0.0;
  return std::abs(a - b) / std::abs(std::nextafter(b, INFINITY) - b);
}

TEST(So3, Atan2UpperIsWithinThreeUlpOfStdAtan2) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  double worst = 0.0;
  for (int i = 0; i < 400000; ++i) {
    double y = std::abs(uniform(rng));
    double x = uniform(rng);
    if (i % 4 == 1) y *= 1e-7;                  // near 0 and near pi
    if (i % 4 == 2) x *= 1e-9;                  // near pi/2
    if (i % 4 == 3) y = std::ldexp(y, -(i % 900));  // tiny angles, down to subnormal ratios
    worst = std::max(worst, ulps_apart(amppi::so3::atan2_upper(y, x), std::atan2(y, x)));
  }
  EXPECT_LE(worst, 3.0);
  // Octant and quadrant edges, exact.
  constexpr double pi = std::numbers::pi;
  EXPECT_EQ(amppi::so3::atan2_upper(0.0, 1.0), 0.0);
  EXPECT_EQ(amppi::so3::atan2_upper(0.0, -1.0), pi);
  EXPECT_EQ(amppi::so3::atan2_upper(1.0, 0.0), pi / 2);
  EXPECT_NEAR(amppi::so3::atan2_upper(1.0, 1.0), pi / 4, 1e-16);
  EXPECT_NEAR(amppi::so3::atan2_upper(1.0, -1.0), 3 * pi / 4, 4e-16);
  EXPECT_EQ(amppi::so3::atan2_upper(0.0, 0.0), 0.0);
  EXPECT_EQ(amppi::so3::atan2_upper(1.0, std::numeric_limits<double>::infinity()), 0.0);
  EXPECT_TRUE(std::isnan(amppi::so3::atan2_upper(std::nan(""), 1.0)));
  EXPECT_TRUE(std::isnan(amppi::so3::atan2_upper(0.5, std::nan(""))));
}

TEST(So3, AngleBetweenIsTheNormOfLogFromZeroToPi) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  for (const double angle : {0.0, 1e-9, 1e-4, 0.3, 1.0, 2.0, 3.0, 3.14159, std::numbers::pi}) {
    for (int i = 0; i < 20; ++i) {
      const Vector3d axis = Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      const Matrix3d r_a = amppi::so3::exp(Vector3d(normal(rng), normal(rng), normal(rng)));
      const Matrix3d r_b = r_a * amppi::so3::exp(angle * axis);
      EXPECT_NEAR(amppi::so3::angle_between(r_a, r_b), angle, 1e-12)
          << "angle " << angle;
      EXPECT_NEAR(amppi::so3::angle_between(r_a, r_b),
                  amppi::so3::log(r_a.transpose() * r_b).norm(), 1e-12);
    }
  }
}

TEST(So3, InterpolateIsTheGeodesicAndMatchesSlerp) {
  const Matrix3d a = amppi::so3::exp(Vector3d(0.1, 0.7, -0.3));
  const Matrix3d b = amppi::so3::exp(Vector3d(-1.0, 0.2, 1.5));
  EXPECT_LT(max_abs(amppi::so3::interpolate(a, b, 0.0) - a), 1e-14);
  EXPECT_LT(max_abs(amppi::so3::interpolate(a, b, 1.0) - b), 1e-14);
  const Eigen::Quaterniond qa = amppi::so3::to_quaternion(a);
  const Eigen::Quaterniond qb = amppi::so3::to_quaternion(b);
  for (double s : {0.25, 0.5, 0.8}) {
    EXPECT_LT(max_abs(amppi::so3::interpolate(a, b, s) - qa.slerp(s, qb).toRotationMatrix()),
              1e-14);
    EXPECT_NEAR(amppi::so3::angle_between(a, amppi::so3::interpolate(a, b, s)),
                s * amppi::so3::angle_between(a, b), 1e-14);
  }
}

TEST(So3, OrthonormalizeRepairsDrift) {
  const Matrix3d r = amppi::so3::exp(Vector3d(0.4, -0.2, 0.9));
  Matrix3d drifted = r;
  drifted(0, 1) += 1e-6;
  drifted(2, 2) -= 2e-6;
  EXPECT_FALSE(amppi::so3::is_rotation(drifted, 1e-9));
  const Matrix3d fixed = amppi::so3::orthonormalize(drifted);
  EXPECT_TRUE(amppi::so3::is_rotation(fixed, 1e-14));
  EXPECT_LT(max_abs(fixed - r), 3e-6);
}

TEST(PoseError, Eq9AttitudeErrorIsSinAngleTimesAxis) {
  // theta_e = 1/2 (R_r^T R - R^T R_r)^vee = sin(angle) * axis of R_r^T R (in F_B).
  const Matrix3d r_ref = amppi::so3::exp(Vector3d(0.3, 0.2, -0.1));
  const Vector3d axis = Vector3d(0.2, -0.9, 0.4).normalized();
  for (double angle : {0.0, 0.01, 0.5, 1.5, 3.0}) {
    const Matrix3d r = r_ref * amppi::so3::exp(angle * axis);
    const Vector3d expected = std::sin(angle) * axis;
    const Matrix3d m = r_ref.transpose() * r;
    EXPECT_LT((amppi::so3::attitude_error(r, r_ref) - expected).norm(), 1e-15);
    EXPECT_LT(
        (amppi::so3::attitude_error(r, r_ref) - 0.5 * amppi::so3::vee(m - m.transpose())).norm(),
        1e-15);
  }
}

TEST(PoseError, Eq9PositionErrorIsInTheBodyFrame) {
  const Matrix3d r_b = amppi::so3::exp(kPi / 2 * Vector3d::UnitZ());  // body x = world y
  const Vector3d r(0.0, 1.0, 0.0);
  const auto q_e = amppi::se3::pose_error(r, r_b, Vector3d::Zero(), r_b);
  EXPECT_LT((q_e.head<3>() - Vector3d::UnitX()).norm(), 1e-15);
  EXPECT_LT(q_e.tail<3>().norm(), 1e-15);
}

}  // namespace
