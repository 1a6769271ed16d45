// The reference double integrator, eqs. (12)-(13): exact for a constant a_r.
#include "amppi/control/reference.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "amppi/lie/so3.hpp"

namespace {

using amppi::ReferenceIntegrator;
using amppi::ReferenceState;
using amppi::Vector6d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

ReferenceState start_state() {
  ReferenceState x;
  x.position = Vector3d(0.5, -1.0, 2.0);
  x.attitude = amppi::so3::exp(Vector3d(0.1, 0.4, -0.8));
  x.linear_velocity = Vector3d(0.3, 0.1, -0.2);
  x.angular_velocity = Vector3d(0.4, -0.2, 0.9);
  return x;
}

// dR/dt = R [omega0 + alpha t]_x by RK4 with tiny steps.
Matrix3d integrate_attitude(Matrix3d r, const Vector3d& omega0, const Vector3d& alpha, double t) {
  const int n = 4000;
  const double h = t / n;
  const auto f = [&](const Matrix3d& rr, double tau) {
    return Matrix3d(rr * amppi::so3::hat(omega0 + alpha * tau));
  };
  for (int i = 0; i < n; ++i) {
    const double tau = i * h;
    const Matrix3d k1 = f(r, tau);
    const Matrix3d k2 = f(r + 0.5 * h * k1, tau + 0.5 * h);
    const Matrix3d k3 = f(r + 0.5 * h * k2, tau + 0.5 * h);
    const Matrix3d k4 = f(r + h * k3, tau + h);
    r += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return r;
}

TEST(ReferenceIntegrator, LinearPartIsExactForConstantAcceleration) {
  // Eqs. (12a)-(12b): one step of any length equals the closed form, and so do many steps.
  Vector6d a;
  a << 1.5, -0.7, 0.3, 0.0, 0.0, 0.0;
  for (int n : {1, 7, 66}) {
    ReferenceState x = start_state();
    const double t = 0.99;
    for (int i = 0; i < n; ++i) ReferenceIntegrator::step(x, a, t / n);
    const ReferenceState x0 = start_state();
    const Vector3d r = x0.position + x0.linear_velocity * t + 0.5 * a.head<3>() * t * t;
    EXPECT_LT((x.position - r).norm(), 1e-14) << n;
    EXPECT_LT((x.linear_velocity - (x0.linear_velocity + a.head<3>() * t)).norm(), 1e-14) << n;
    EXPECT_EQ(x.acceleration, a);
  }
}

TEST(ReferenceIntegrator, AttitudeIsExactWhenTheAngularAccelerationIsAlongTheRate) {
  // Eq. (12c) with alpha parallel to omega_r (or omega_r = 0): R(t) = R0 Exp(w0 t + alpha t^2/2).
  ReferenceState x0 = start_state();
  for (double k : {0.0, 2.5, -1.0}) {
    Vector6d a = Vector6d::Zero();
    a.tail<3>() = k * x0.angular_velocity;
    ReferenceState x = x0;
    const double t = 0.99;
    for (int i = 0; i < 66; ++i) ReferenceIntegrator::step(x, a, t / 66);
    const Matrix3d expected =
        x0.attitude * amppi::so3::exp(x0.angular_velocity * t + 0.5 * a.tail<3>() * t * t);
    EXPECT_LT((x.attitude - expected).cwiseAbs().maxCoeff(), 1e-14) << k;
    EXPECT_LT((x.angular_velocity - (x0.angular_velocity + a.tail<3>() * t)).norm(), 1e-14);
  }
  // From rest, any direction.
  ReferenceState rest;
  Vector6d a = Vector6d::Zero();
  a.tail<3>() = Vector3d(1.0, -2.0, 0.5);
  ReferenceIntegrator::step(rest, a, 0.5);
  EXPECT_LT((rest.attitude - amppi::so3::exp(0.125 * a.tail<3>())).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(ReferenceIntegrator, AttitudeMagnusStepIsFourthOrderOtherwise) {
  // alpha not along omega_r: the closed form does not exist; against an RK4 solution the local
  // error of one step falls by ~32 per halving (O(dt^5)) and is ~1e-11 rad at dt = 15 ms.
  ReferenceState x0 = start_state();
  x0.angular_velocity = Vector3d(2.0, 0.0, 0.0);
  Vector6d a = Vector6d::Zero();
  a.tail<3>() = Vector3d(0.0, 3.0, 0.0);
  const auto local_error = [&](double dt) {
    ReferenceState x = x0;
    ReferenceIntegrator::step(x, a, dt);
    const Matrix3d exact = integrate_attitude(x0.attitude, x0.angular_velocity, a.tail<3>(), dt);
    return amppi::so3::angle_between(x.attitude, exact);
  };
  const double e1 = local_error(0.12);
  const double e2 = local_error(0.06);
  EXPECT_GT(e1 / e2, 25.0);
  EXPECT_LT(e1 / e2, 40.0);
  EXPECT_LT(local_error(0.015), 1e-10);
  // A whole 0.99 s horizon in 66 steps.
  ReferenceState x = x0;
  for (int i = 0; i < 66; ++i) ReferenceIntegrator::step(x, a, 0.015);
  const Matrix3d exact = integrate_attitude(x0.attitude, x0.angular_velocity, a.tail<3>(), 0.99);
  EXPECT_LT(amppi::so3::angle_between(x.attitude, exact), 1e-8);
  EXPECT_TRUE(amppi::so3::is_rotation(x.attitude, 1e-14));
}

}  // namespace
