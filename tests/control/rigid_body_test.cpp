// Rigid-body AM dynamics, eqs. (1)-(4): the terms of eq. (3), hover, and the integrator's
// invariants (SO(3), momentum, energy) and its order of accuracy.
#include "amppi/control/rigid_body.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "amppi/lie/so3.hpp"

namespace {

using amppi::RigidBody;
using amppi::RigidBodyParams;
using amppi::RigidBodyState;
using amppi::Vector6d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

RigidBodyState tumbling_state() {
  RigidBodyState x;
  x.position = Vector3d(1.0, -2.0, 3.0);
  x.attitude = amppi::so3::exp(Vector3d(0.3, -0.5, 1.1));
  x.linear_velocity = Vector3d(0.5, 0.2, -0.3);
  x.angular_velocity = Vector3d(2.0, -1.0, 3.0);  // far from a principal axis: it tumbles
  return x;
}

TEST(RigidBody, HoverWrenchKeepsTheBodyAtRest) {
  const RigidBody body;
  RigidBodyState x;
  x.attitude = amppi::so3::exp(Vector3d(0.2, -0.1, 0.7));  // tilted: gravity is not along z_B
  const Vector6d hover = body.gravity_wrench(x.attitude);
  EXPECT_NEAR(hover.head<3>().norm(), 4.4 * 9.81, 1e-12);
  EXPECT_LT(body.twist_derivative(x, hover, Vector6d::Zero()).norm(), 1e-14);
  const RigidBodyState x0 = x;
  for (int i = 0; i < 1000; ++i) body.integrate(x, hover, Vector6d::Zero(), 0.004);
  EXPECT_LT((x.position - x0.position).norm(), 1e-12);
  EXPECT_LT((x.attitude - x0.attitude).norm(), 1e-12);
}

TEST(RigidBody, TwistDerivativeIsEq3WithTheMassInTheCoriolisTerm) {
  RigidBodyParams p;
  p.mass = 2.0;
  p.inertia_diagonal = Vector3d(0.1, 0.2, 0.3);
  p.gravity = 9.0;
  const RigidBody body(p);
  const RigidBodyState x = tumbling_state();
  Vector6d w_c, w_ext;
  w_c << 1.0, 2.0, 30.0, 0.1, -0.2, 0.3;
  w_ext << -0.5, 0.0, 1.0, 0.05, 0.0, -0.1;
  // J tdot + C(t) t + m g = w_c + w_ext, with C(t) t = [m w x v; w x I w] (eq. 4, m restored).
  const Vector6d d = body.twist_derivative(x, w_c, w_ext);
  const Vector3d& v = x.linear_velocity;
  const Vector3d& w = x.angular_velocity;
  const Matrix3d inertia = p.inertia_diagonal.asDiagonal();
  Vector6d lhs;
  lhs.head<3>() = p.mass * d.head<3>() + p.mass * amppi::so3::hat(w) * v +
                  p.mass * x.attitude.transpose() * Vector3d(0, 0, p.gravity);
  lhs.tail<3>() = inertia * d.tail<3>() - amppi::so3::hat(inertia * w) * w;
  EXPECT_LT((lhs - (w_c + w_ext)).norm(), 1e-12);
  // The world-frame acceleration of the centre is (f_c + f_ext) / m + gravity, whatever w is.
  const Vector3d accel_world = x.attitude * (d.head<3>() + w.cross(v));
  const Vector3d expected =
      x.attitude * (w_c + w_ext).head<3>() / p.mass - Vector3d(0, 0, p.gravity);
  EXPECT_LT((accel_world - expected).norm(), 1e-12);
}

TEST(RigidBody, FreeFallIsIntegratedExactly) {
  const RigidBody body;
  RigidBodyState x;
  x.linear_velocity = Vector3d(1.0, 0.0, 2.0);
  const double h = 0.01;
  for (int i = 0; i < 100; ++i) body.integrate(x, Vector6d::Zero(), Vector6d::Zero(), h);
  const double t = 1.0;
  EXPECT_LT((x.position - Vector3d(t, 0.0, 2.0 * t - 0.5 * 9.81 * t * t)).norm(), 1e-12);
  EXPECT_LT((x.linear_velocity - Vector3d(1.0, 0.0, 2.0 - 9.81 * t)).norm(), 1e-12);
}

TEST(RigidBody, TorqueFreeTumblingStaysOnSo3AndConservesMomentumAndEnergy) {
  RigidBodyParams p;
  p.gravity = 0.0;
  const RigidBody body(p);
  RigidBodyState x = tumbling_state();
  const Vector3d inertia = p.inertia_diagonal;
  const auto momentum = [&](const RigidBodyState& s) {
    return Vector3d(s.attitude * inertia.cwiseProduct(s.angular_velocity));
  };
  const auto energy = [&](const RigidBodyState& s) {
    return 0.5 * s.angular_velocity.dot(inertia.cwiseProduct(s.angular_velocity)) +
           0.5 * p.mass * s.linear_velocity.squaredNorm();
  };
  const Vector3d l0 = momentum(x);
  const double e0 = energy(x);
  const Vector3d p0 = x.attitude * x.linear_velocity * p.mass;  // linear momentum in F_W
  // 10 s at 250 Hz. Both momenta in F_W are conserved by construction (to rounding, 1e-11 after
  // 2500 steps); the kinetic energy is not, and drifts by less than 1e-3 (the integrator is not
  // symplectic).
  for (int i = 0; i < 2500; ++i) body.integrate(x, Vector6d::Zero(), Vector6d::Zero(), 0.004);
  EXPECT_TRUE(amppi::so3::is_rotation(x.attitude, 1e-13));
  EXPECT_LT((momentum(x) - l0).norm() / l0.norm(), 1e-10);
  EXPECT_LT((x.attitude * x.linear_velocity * p.mass - p0).norm(), 1e-10 * p0.norm());
  EXPECT_LT(std::abs(energy(x) - e0) / e0, 1e-3);
}

TEST(RigidBody, IntegratorIsSecondOrder) {
  // A tumbling body under a constant body-frame wrench and gravity, 1 s; the error against a
  // fine-step solution falls by ~4 when the step halves.
  const RigidBody body;
  Vector6d w;
  w << 3.0, -1.0, 45.0, 0.2, 0.1, -0.3;
  const auto run = [&](int n) {
    RigidBodyState x = tumbling_state();
    for (int i = 0; i < n; ++i) body.integrate(x, w, Vector6d::Zero(), 1.0 / n);
    return x;
  };
  const RigidBodyState exact = run(1 << 14);
  const auto error = [&](const RigidBodyState& x) {
    return (x.position - exact.position).norm() +
           amppi::so3::angle_between(x.attitude, exact.attitude) +
           (x.linear_velocity - exact.linear_velocity).norm() +
           (x.angular_velocity - exact.angular_velocity).norm();
  };
  const double e1 = error(run(250));
  const double e2 = error(run(500));
  const double e3 = error(run(1000));
  EXPECT_GT(e1 / e2, 3.5);
  EXPECT_LT(e1 / e2, 4.5);
  EXPECT_GT(e2 / e3, 3.5);
  EXPECT_LT(e2 / e3, 4.5);
  std::printf("integrator errors at 250/500/1000 Hz: %.3g %.3g %.3g\n", e1, e2, e3);
  EXPECT_LT(e1, 1e-2);  // at the paper's 250 Hz, with rates of a few rad/s
}

void expect_invalid(const RigidBodyParams& p, const std::string& field) {
  try {
    RigidBody body(p);
    ADD_FAILURE() << "no exception for " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(RigidBody, InvalidParametersThrowNamingTheField) {
  RigidBodyParams p;
  p.mass = 0.0;
  expect_invalid(p, "mass = 0");
  p.mass = -1.0;
  expect_invalid(p, "mass = -1");
  p.mass = std::nan("");
  expect_invalid(p, "mass = nan");
  p = {};
  p.inertia_diagonal.y() = -0.1;
  expect_invalid(p, "inertia_diagonal[1] = -0.1");
  p = {};
  p.inertia_diagonal.z() = INFINITY;
  expect_invalid(p, "inertia_diagonal[2] = inf");
  p = {};
  p.gravity = -9.81;
  expect_invalid(p, "gravity = -9.81");
  EXPECT_NO_THROW(RigidBodyParams{}.validate());
}

}  // namespace
