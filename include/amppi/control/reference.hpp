// The reference state x_r of the impedance controller and its double integrator, eqs. (12)-(13):
// reference acceleration a_r -> reference twist -> reference pose.
#pragma once

#include <Eigen/Core>

#include "amppi/control/types.hpp"
#include "amppi/lie/detail/mat3.hpp"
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
    const Eigen::Vector3d a_lin = a_r.head<3>();
    const Eigen::Vector3d alpha = a_r.tail<3>();
    x_r.position += dt * x_r.linear_velocity + (0.5 * dt * dt) * a_lin;
    x_r.linear_velocity += dt * a_lin;
    const Eigen::Vector3d omega = x_r.angular_velocity;
    const Eigen::Vector3d magnus =
        dt * omega + (0.5 * dt * dt) * alpha + (dt * dt * dt * (1.0 / 12.0)) * omega.cross(alpha);
    x_r.attitude = detail::mul(x_r.attitude, so3::exp(magnus));
    x_r.angular_velocity += dt * alpha;
    x_r.acceleration = a_r;
  }
};

}  // namespace amppi
