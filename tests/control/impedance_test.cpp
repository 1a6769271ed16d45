// The impedance law, eqs. (8)-(10), closed around the rigid body of eqs. (1)-(4) at the paper's
// controller rate: steady state under a constant external wrench, the second-order transient of
// (J_v, D_v, K_v), reference tracking, saturation and parameter checks.
#include "amppi/control/impedance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "amppi/control/reference.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/lie/so3.hpp"

namespace {

using amppi::ImpedanceController;
using amppi::ImpedanceParams;
using amppi::Matrix6d;
using amppi::ReferenceIntegrator;
using amppi::ReferenceState;
using amppi::RigidBody;
using amppi::RigidBodyParams;
using amppi::RigidBodyState;
using amppi::Vector6d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kControllerPeriod = 0.004;  // r_c = 250 Hz

Vector6d wrench(double fx, double fy, double fz, double tx, double ty, double tz) {
  Vector6d w;
  w << fx, fy, fz, tx, ty, tz;
  return w;
}

/// The digital loop: every `period` the controller computes w_c from the state and the reference
/// at that instant and holds it while the body integrates (in `substeps` plant steps).
struct ClosedLoop {
  RigidBody body;
  ImpedanceController controller;
  Vector6d w_ext = Vector6d::Zero();
  Vector6d w_ext_estimate = Vector6d::Zero();
  double period = kControllerPeriod;
  int substeps = 1;

  void step(RigidBodyState& x, const ReferenceState& ref) const {
    const Vector6d w_c = controller.wrench(x, ref, w_ext_estimate);
    for (int i = 0; i < substeps; ++i) body.integrate(x, w_c, w_ext, period / substeps);
  }
};

/// Unit step response y(t) of J y'' + D y' + K y = K (y(0) = y'(0) = 0), scalar.
double step_response(double j, double d, double k, double t) {
  const double sigma = d / (2.0 * j);
  const double disc = sigma * sigma - k / j;
  if (disc < 0.0) {
    const double wd = std::sqrt(-disc);
    return 1.0 - std::exp(-sigma * t) * (std::cos(wd * t) + sigma / wd * std::sin(wd * t));
  }
  const double s1 = -sigma + std::sqrt(disc);
  const double s2 = -sigma - std::sqrt(disc);
  return 1.0 - (s2 * std::exp(s1 * t) - s1 * std::exp(s2 * t)) / (s2 - s1);
}

TEST(Impedance, AtTheReferenceTheCommandIsTheHoverWrench) {
  const ImpedanceController controller;
  RigidBodyState x;
  x.position = Vector3d(1, 2, 3);
  x.attitude = amppi::so3::exp(Vector3d(0.1, -0.3, 1.0));
  ReferenceState ref;
  ref.position = x.position;
  ref.attitude = x.attitude;
  const Vector6d w = controller.wrench(x, ref);
  EXPECT_LT((w - RigidBody().gravity_wrench(x.attitude)).norm(), 1e-12);
  EXPECT_LT(ImpedanceController::pose_error(x, ref).norm(), 1e-15);
}

TEST(Impedance, ErrorsAreInTheBodyFrame) {
  // Body yawed by 90 deg: a world-y offset is a body-x error; v_r in F_W appears rotated.
  RigidBodyState x;
  x.attitude = amppi::so3::exp(M_PI / 2 * Vector3d::UnitZ());
  x.position = Vector3d(0.0, 0.2, 0.0);
  x.linear_velocity = Vector3d(0.5, 0.0, 0.0);  // body x = world y
  ReferenceState ref;
  ref.attitude = x.attitude;
  ref.linear_velocity = Vector3d(0.0, 0.5, 0.0);  // world y
  ref.angular_velocity = Vector3d(0.0, 0.0, 1.0);
  x.angular_velocity = Vector3d(0.0, 0.0, 1.0);
  const Vector6d q_e = ImpedanceController::pose_error(x, ref);
  const Vector6d t_e = ImpedanceController::twist_error(x, ref);
  EXPECT_LT((q_e.head<3>() - Vector3d(0.2, 0.0, 0.0)).norm(), 1e-15);
  EXPECT_LT(t_e.norm(), 1e-15);
}

TEST(Impedance, ConstantExternalWrenchSettlesToTheStiffnessOffsetOfEq8) {
  // J_v = J, no estimate: K_v q_e = w_ext at rest (eq. 8). Forces and torques on all axes.
  ClosedLoop loop;
  loop.w_ext = wrench(3.0, -1.5, 2.0, 0.6, -0.9, 1.2);
  RigidBodyState x;
  const ReferenceState ref;                           // hover at the origin
  for (int i = 0; i < 15000; ++i) loop.step(x, ref);  // 60 s: e^{-0.57 * 60} ~ 1e-15
  const Vector6d q_e = ImpedanceController::pose_error(x, ref);
  const Vector6d expected = ImpedanceParams::paper().stiffness.inverse() * loop.w_ext;
  EXPECT_LT((q_e - expected).cwiseAbs().maxCoeff(), 1e-9) << q_e.transpose();
  EXPECT_LT(x.twist().norm(), 1e-9);
  // The position offset itself is R_B K_pos^{-1} f_ext: with a 2 deg tilt, close to f / 15.
  EXPECT_LT((x.position - loop.w_ext.head<3>() / 15.0).norm(), 5e-3);
}

TEST(Impedance, TransientIsTheSecondOrderResponseOfJvDvKv) {
  // A step of external force along x_B and torque about z_B from rest at the reference. By eq. (8)
  // the position error follows m x'' + 5 x' + 15 x = f (zeta = 0.31, underdamped) and the yaw
  // error sin(psi) follows, for small psi, Izz psi'' + 15 psi' + 60 psi = tau (overdamped).
  // Tolerance: 1 % of the steady value at 250 Hz (the zero-order hold of a digital controller
  // lags by half a period; measured 0.73 % on the fast yaw pole), 0.1 % at 2.5 kHz.
  const double f = 3.0;
  const double tau = 1.2;  // psi_ss = asin(0.02): the sin(psi) ~ psi linearisation is 7e-5 relative
  for (const double period : {kControllerPeriod, kControllerPeriod / 10}) {
    ClosedLoop loop;
    loop.period = period;
    loop.w_ext = wrench(f, 0.0, 0.0, 0.0, 0.0, tau);
    const double tolerance = period == kControllerPeriod ? 1e-2 : 1e-3;
    RigidBodyState x;
    const ReferenceState ref;
    double worst_x = 0.0, worst_psi = 0.0;
    const int n = static_cast<int>(std::lround(8.0 / period));
    for (int i = 1; i <= n; ++i) {
      loop.step(x, ref);
      const double t = i * period;
      const Vector6d q_e = ImpedanceController::pose_error(x, ref);
      worst_x = std::max(worst_x, std::abs(q_e[0] - f / 15.0 * step_response(4.4, 5.0, 15.0, t)));
      worst_psi =
          std::max(worst_psi, std::abs(q_e[5] - tau / 60.0 * step_response(0.15, 15.0, 60.0, t)));
    }
    EXPECT_LT(worst_x / (f / 15.0), tolerance) << "period " << period;
    EXPECT_LT(worst_psi / (tau / 60.0), tolerance) << "period " << period;
  }
}

TEST(Impedance, WithAnExactEstimateTheVirtualInertiaShapesTheResponse) {
  // J_v = 2 J with w_ext_estimate = w_ext: eq. (10)'s (J J_v^{-1} - I) term makes the loop
  // behave as J_v xdd + D_v xd + K_v x = w_ext (eq. 8); without the estimate it would not.
  RigidBodyParams body;
  ImpedanceParams p = ImpedanceParams::paper(body);
  p.virtual_inertia = 2.0 * ImpedanceParams::total_inertia(body);
  ClosedLoop loop{RigidBody(body), ImpedanceController(body, p)};
  loop.period = kControllerPeriod / 10;
  loop.w_ext = wrench(0.0, 0.0, -4.0, 0.0, 0.0, 0.0);
  loop.w_ext_estimate = loop.w_ext;
  RigidBodyState x;
  const ReferenceState ref;
  double worst = 0.0;
  for (int i = 1; i <= 20000; ++i) {  // 8 s
    loop.step(x, ref);
    const double t = i * loop.period;
    worst = std::max(worst,
                     std::abs(x.position.z() - (-4.0 / 15.0) * step_response(8.8, 5.0, 15.0, t)));
  }
  EXPECT_LT(worst / (4.0 / 15.0), 1e-3);
}

/// A feasible reference: a_r(t) smooth, integrated by eqs. (12)-(13) at the controller rate.
/// It climbs, translates along a curve and yaws by ~100 deg with roll/pitch wobble in 4 s.
Vector6d smooth_acceleration(double t) {
  const double w = 2.0 * M_PI / 4.0;
  Vector6d a;
  a << 0.8 * std::sin(w * t), 0.6 * std::sin(2 * w * t), 0.3 * std::cos(w * t),
      0.4 * std::sin(3 * w * t), -0.3 * std::sin(2 * w * t), 1.5 * std::cos(0.5 * w * t);
  return a;
}

struct TrackingError {
  double position = 0.0;  // max |r - r_r| [m]
  double attitude = 0.0;  // max angle(R_B, R_{B,r}) [rad]
};

TrackingError track(const ImpedanceParams& params, double period) {
  const RigidBodyParams body;
  ClosedLoop loop{RigidBody(body), ImpedanceController(body, params)};
  loop.period = period;
  loop.substeps = 4;
  ReferenceState ref;
  ref.position = Vector3d(0.0, 0.0, 1.0);
  ref.linear_velocity = Vector3d(0.5, 0.0, 0.0);
  ref.angular_velocity = Vector3d(0.0, 0.0, 0.5);
  RigidBodyState x;  // starts exactly on the reference
  x.position = ref.position;
  x.linear_velocity = ref.linear_velocity;
  x.angular_velocity = ref.angular_velocity;
  TrackingError e;
  const int n = static_cast<int>(std::lround(4.0 / period));
  for (int i = 0; i < n; ++i) {  // 4 s
    ref.acceleration = smooth_acceleration((i + 0.5) * period);
    loop.step(x, ref);
    ReferenceIntegrator::step(ref, ref.acceleration, period);
    e.position = std::max(e.position, (x.position - ref.position).norm());
    e.attitude = std::max(e.attitude, amppi::so3::angle_between(x.attitude, ref.attitude));
  }
  return e;
}

TEST(Impedance, FeasibleReferenceIsTrackedWithJvEqualJ) {
  // J_v = J, no external wrench: starting on the reference, the AM stays on it up to the
  // zero-order hold of the digital loop, an error proportional to the controller period:
  // < 5 mm and < 0.01 deg over the 4 s manoeuvre at 250 Hz (measured 3.0 mm, 1e-4 deg), ten
  // times less at 2.5 kHz.
  const TrackingError e = track(ImpedanceParams::paper(), kControllerPeriod);
  EXPECT_LT(e.position, 5e-3);
  EXPECT_LT(e.attitude, 0.01 * M_PI / 180.0);
  const TrackingError fast = track(ImpedanceParams::paper(), kControllerPeriod / 10);
  EXPECT_LT(fast.position, 5e-4);
  EXPECT_LT(fast.attitude, 0.001 * M_PI / 180.0);
}

TEST(Impedance, Eq10AsPrintedLeavesATrackingErrorWhenTheReferenceTurns) {
  // Without the transport terms (omega x t_r) the same manoeuvre drifts by about a metre
  // (measured 1.19 m), whatever the rate: the reason transport_feedforward is on by default.
  ImpedanceParams literal = ImpedanceParams::paper();
  literal.transport_feedforward = false;
  const TrackingError without = track(literal, kControllerPeriod);
  EXPECT_GT(without.position, 0.5);
}

TEST(Impedance, GeneralMatricesUseTheFullProducts) {
  // Off-diagonal (still positive definite) gains take the matrix path; it must agree with a
  // direct evaluation of eq. (10).
  const RigidBodyParams body;
  ImpedanceParams p = ImpedanceParams::paper(body);
  p.stiffness(0, 1) = p.stiffness(1, 0) = 2.0;
  p.damping(3, 4) = p.damping(4, 3) = 1.0;
  p.virtual_inertia(0, 0) = 5.0;
  const ImpedanceController controller(body, p);
  RigidBodyState x;
  x.position = Vector3d(0.1, -0.2, 0.3);
  x.attitude = amppi::so3::exp(Vector3d(0.2, 0.1, -0.3));
  x.linear_velocity = Vector3d(0.3, 0.2, -0.1);
  x.angular_velocity = Vector3d(-0.2, 0.4, 0.1);
  ReferenceState ref;
  ref.attitude = amppi::so3::exp(Vector3d(0.0, 0.1, 0.2));
  ref.linear_velocity = Vector3d(0.1, 0.0, 0.2);
  ref.angular_velocity = Vector3d(0.0, 0.3, 0.0);
  ref.acceleration = wrench(0.2, -0.1, 0.3, 0.1, 0.0, -0.2);
  const Vector6d w_hat = wrench(1.0, 0.5, -0.5, 0.1, 0.2, 0.0);

  const Matrix6d j = ImpedanceParams::total_inertia(body);
  const Matrix6d g = j * p.virtual_inertia.inverse();
  const Matrix3d rt = x.attitude.transpose();
  Vector6d a_b;
  a_b.head<3>() =
      rt * ref.acceleration.head<3>() - x.angular_velocity.cross(rt * ref.linear_velocity);
  a_b.tail<3>() = rt * ref.attitude * ref.acceleration.tail<3>() -
                  x.angular_velocity.cross(rt * ref.attitude * ref.angular_velocity);
  const RigidBody rb(body);
  const Vector6d expected = (g - Matrix6d::Identity()) * w_hat -
                            g * (p.damping * ImpedanceController::twist_error(x, ref) +
                                 p.stiffness * ImpedanceController::pose_error(x, ref)) +
                            rb.coriolis_wrench(x.linear_velocity, x.angular_velocity) + j * a_b +
                            rb.gravity_wrench(x.attitude);
  EXPECT_LT((controller.wrench(x, ref, w_hat) - expected).norm(), 1e-12);
}

TEST(Impedance, WrenchLimitSaturatesEachAxis) {
  ImpedanceParams p = ImpedanceParams::paper();
  p.wrench_limit = wrench(10.0, 10.0, 60.0, 1.0, 1.0, 0.5);
  const ImpedanceController limited(RigidBodyParams{}, p);
  const ImpedanceController free;
  RigidBodyState x;
  x.position = Vector3d(-5.0, 0.2, -1.0);  // far from the reference
  x.attitude = amppi::so3::exp(Vector3d(0.0, 0.0, 1.0));
  const ReferenceState ref;
  const Vector6d w_free = free.wrench(x, ref);
  const Vector6d w = limited.wrench(x, ref);
  for (int i = 0; i < 6; ++i) {
    EXPECT_LE(std::abs(w[i]), (*p.wrench_limit)[i]);
    EXPECT_EQ(w[i], std::clamp(w_free[i], -(*p.wrench_limit)[i], (*p.wrench_limit)[i]));
  }
  // saturate() is the same bound for a wrench changed after wrench(); saturated() says when
  // a component sits on it.
  EXPECT_EQ(limited.saturate(w_free), w);
  EXPECT_TRUE(limited.saturated(w));
  EXPECT_FALSE(limited.saturated(0.5 * *p.wrench_limit));
  EXPECT_FALSE(free.saturated(w_free));
  EXPECT_EQ(free.saturate(w_free), w_free);
}

TEST(Impedance, ThePlatformsBoundsHoldItsWeightOnEveryAxis) {
  // An omnidirectional platform holds its weight in any orientation (fully_actuated_wrench_limit).
  const Vector6d limit = amppi::fully_actuated_wrench_limit();
  const RigidBodyParams body;
  for (int i = 0; i < 3; ++i) EXPECT_GE(limit[i], body.mass * body.gravity);
  EXPECT_GE(limit[2], 2.0 * body.mass * body.gravity);
  ImpedanceParams p = ImpedanceParams::paper();
  p.wrench_limit = limit;
  EXPECT_NO_THROW(p.validate());
}

void expect_invalid(const ImpedanceParams& p, const std::string& field) {
  try {
    ImpedanceController c(RigidBodyParams{}, p);
    ADD_FAILURE() << "no exception for " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(Impedance, InvalidParametersThrowNamingTheField) {
  ImpedanceParams p;
  p.stiffness(2, 2) = -1.0;
  expect_invalid(p, "stiffness = ");
  expect_invalid(p, "positive definite");
  p = {};
  p.damping.setZero();
  expect_invalid(p, "damping = ");
  p = {};
  p.virtual_inertia(4, 4) = std::nan("");
  expect_invalid(p, "virtual_inertia = ");
  expect_invalid(p, "finite");
  p = {};
  p.wrench_limit = Vector6d::Constant(5.0);
  (*p.wrench_limit)[3] = 0.0;
  expect_invalid(p, "wrench_limit[3] = 0");
  RigidBodyParams body;
  body.mass = -4.4;
  EXPECT_THROW(ImpedanceController(body, ImpedanceParams{}), std::invalid_argument);
  EXPECT_NO_THROW(ImpedanceParams::paper().validate());
}

TEST(Impedance, PaperDefaultsAreTableI) {
  const ImpedanceParams p = ImpedanceParams::paper();
  Vector6d j, d, k;
  j << 4.4, 4.4, 4.4, 0.07, 0.08, 0.15;
  d << 5, 5, 5, 15, 15, 15;
  k << 15, 15, 15, 60, 60, 60;
  EXPECT_EQ(p.virtual_inertia, Matrix6d(j.asDiagonal()));
  EXPECT_EQ(p.damping, Matrix6d(d.asDiagonal()));
  EXPECT_EQ(p.stiffness, Matrix6d(k.asDiagonal()));
  EXPECT_FALSE(p.wrench_limit.has_value());
  EXPECT_EQ(ImpedanceParams{}.virtual_inertia, p.virtual_inertia);
}

}  // namespace
