// The reference state x_r of the impedance controller and its double integrator, eqs. (12)-(13):
// reference acceleration a_r -> reference twist -> reference pose; the integrator written once
// over the scalar type (double for ReferenceState, Lanes<W> for FreeFlightModel::Batch).
#pragma once

#include <Eigen/Core>

#include "amppi/control/types.hpp"
#include "amppi/core/lanes.hpp"
#include "amppi/lie/small_geometry.hpp"
#include "amppi/lie/so3.hpp"

namespace amppi {

/// x_r of eqs. (12)-(13): reference pose, twist and the acceleration held over the last step.
struct ReferenceState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();         ///< r_r, in F_W
  Eigen::Matrix3d attitude = Eigen::Matrix3d::Identity();     ///< R_{B,r}, reference body to world
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();  ///< v_r, in F_W (eq. 12b)
  Eigen::Vector3d angular_velocity =
      Eigen::Vector3d::Zero();  ///< omega_r, in the reference body frame (eq. 12c)
  /// a_r = [dv_r/dt; domega_r/dt] held over the last step: linear part in F_W, angular part in
  /// the reference body frame.
  Vector6d acceleration = Vector6d::Zero();

  /// Whether every entry is finite.
  bool all_finite() const {
    return position.allFinite() && attitude.allFinite() && linear_velocity.allFinite() &&
           angular_velocity.allFinite() && acceleration.allFinite();
  }
};

/// ReferenceState over a scalar type T: double, or Lanes<W> for W references at once. What
/// ReferenceIntegrator::step's template advances.
template <class T>
struct ReferenceStateOf {
  Vec3<T> position;          ///< r_r, in F_W
  Mat3<T> attitude;          ///< R_{B,r}, reference body to world
  Vec3<T> linear_velocity;   ///< v_r, in F_W
  Vec3<T> angular_velocity;  ///< omega_r, in the reference body frame
  Vec6<T> acceleration;      ///< a_r held over the last step (as ReferenceState's)
};

/// x as a ReferenceStateOf<double>.
AMPPI_LANES_INLINE ReferenceStateOf<double> state_of(const ReferenceState& x) {
  return {vec3(x.position), mat3(x.attitude), vec3(x.linear_velocity), vec3(x.angular_velocity),
          vec6(x.acceleration)};
}
/// Writes s into x.
AMPPI_LANES_INLINE void assign(ReferenceState& x, const ReferenceStateOf<double>& s) {
  x.position = to_eigen(s.position);
  x.attitude = to_eigen(s.attitude);
  x.linear_velocity = to_eigen(s.linear_velocity);
  x.angular_velocity = to_eigen(s.angular_velocity);
  x.acceleration = to_eigen(s.acceleration);
}
/// Sets lane l of s to x.
template <int W>
AMPPI_LANES_INLINE void set_lane(ReferenceStateOf<Lanes<W>>& s, int l, const ReferenceState& x) {
  set_lane(s.position, l, x.position);
  set_lane(s.attitude, l, x.attitude);
  set_lane(s.linear_velocity, l, x.linear_velocity);
  set_lane(s.angular_velocity, l, x.angular_velocity);
  set_lane(s.acceleration, l, x.acceleration);
}
/// Writes lane l of s into x.
template <int W>
AMPPI_LANES_INLINE void read_lane(const ReferenceStateOf<Lanes<W>>& s, int l, ReferenceState& x) {
  x.position = get_lane(s.position, l);
  x.attitude = get_lane(s.attitude, l);
  x.linear_velocity = get_lane(s.linear_velocity, l);
  x.angular_velocity = get_lane(s.angular_velocity, l);
  x.acceleration = get_lane(s.acceleration, l);
}

/// Integrates eqs. (12a)-(12c) over one step with a_r held constant.
struct ReferenceIntegrator {
  /// Advances x_r by dt under a_r and stores a_r in x_r.acceleration.
  ///
  /// Linear part, eqs. (12a)-(12b): exact, v_r += a dt and r_r += v_r dt + a dt^2 / 2.
  /// Angular part, eq. (12a) exact: omega_r += alpha dt. Attitude, eq. (12c), with the body rate
  /// omega(tau) = omega_r + alpha tau: R_{B,r} += Exp(Omega) with the Magnus expansion
  ///   Omega = omega_r dt + alpha dt^2 / 2 + (omega_r x alpha) dt^3 / 12,
  /// which is exact whenever alpha is parallel to omega_r (in particular alpha = 0 or
  /// omega_r = 0) and otherwise has a local error O(|omega_r|^2 |alpha| dt^5), about 1e-11 rad
  /// per 15 ms step at |omega_r| = 2 rad/s, |alpha| = 3 rad/s^2.
  static void step(ReferenceState& x_r, const Vector6d& a_r, double dt) {
    ReferenceStateOf<double> s = state_of(x_r);
    step(s, vec6(a_r), dt);
    assign(x_r, s);
    x_r.acceleration = a_r;
  }

  /// step() on a state of T (double, or Lanes<W>: every lane under its own a_r): the one
  /// implementation of eqs. (12)-(13), which the overload above runs with T = double. It leaves
  /// x_r.acceleration to the caller (a_r may be x_r.acceleration itself, as in
  /// FreeFlightModel::step, which stores it once for all its controller periods).
  template <GeometryScalar T>
  AMPPI_LANES_INLINE static void step(ReferenceStateOf<T>& x_r, const Vec6<T>& a_r, double dt) {
    const Vec3<T>& a_lin = a_r.linear;
    const Vec3<T>& alpha = a_r.angular;
    x_r.position = x_r.position + (dt * x_r.linear_velocity + (0.5 * dt * dt) * a_lin);
    x_r.linear_velocity = x_r.linear_velocity + dt * a_lin;
    const Vec3<T> omega = x_r.angular_velocity;
    const Vec3<T> magnus = (dt * omega + (0.5 * dt * dt) * alpha) +
                           (dt * dt * dt * (1.0 / 12.0)) * cross(omega, alpha);
    x_r.attitude = mul(x_r.attitude, so3::exp(magnus));
    x_r.angular_velocity = x_r.angular_velocity + dt * alpha;
  }
};

}  // namespace amppi
