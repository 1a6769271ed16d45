// Newton-Euler dynamics of the aerial manipulator as a free rigid body, eqs. (1)-(4), and the
// integrator that advances it on SE(3) x R^6 under a wrench held over one controller period.
#pragma once

#include <Eigen/Core>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/types.hpp"
#include "amppi/lie/detail/mat3.hpp"
#include "amppi/lie/so3.hpp"

namespace amppi {

/// Mass, principal inertia and gravity of the AM (Table I defaults).
struct RigidBodyParams {
  double mass = 4.4;                                   ///< m [kg]
  Eigen::Vector3d inertia_diagonal{0.07, 0.08, 0.15};  ///< I = diag[Ixx, Iyy, Izz] [kg m^2]
  double gravity = 9.81;                               ///< |g| [m/s^2], acting along -z_W

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    detail::require_positive("RigidBodyParams", "mass", mass);
    for (int i = 0; i < 3; ++i) {
      detail::require_positive("RigidBodyParams", "inertia_diagonal[" + std::to_string(i) + "]",
                               inertia_diagonal[i]);
    }
    if (!(std::isfinite(gravity) && gravity >= 0.0)) {
      detail::fail_parameter("RigidBodyParams", "gravity", detail::to_text(gravity),
                             "finite and >= 0; it is the magnitude, acting along -z_W");
    }
  }

  /// J = diag[m m m Ixx Iyy Izz], the total inertia of eq. (3).
  Vector6d total_inertia_diagonal() const {
    Vector6d j;
    j << mass, mass, mass, inertia_diagonal;
    return j;
  }
};

/// The AM state x = [q, t]: pose q = (r, R_B) and twist t = [v; omega].
struct RigidBodyState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();          ///< r, in F_W
  Eigen::Matrix3d attitude = Eigen::Matrix3d::Identity();      ///< R_B, body to world
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();   ///< v, in F_B
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  ///< omega, in F_B

  /// Whether every entry is finite (the solver drops rollouts whose state is not).
  bool all_finite() const {
    return position.allFinite() && attitude.allFinite() && linear_velocity.allFinite() &&
           angular_velocity.allFinite();
  }

  /// The twist t = [v; omega] of eq. (3).
  Vector6d twist() const {
    Vector6d t;
    t << linear_velocity, angular_velocity;
    return t;
  }
};

/// The AM as a rigid body under command and external wrenches, both [force; torque] in F_B.
///
/// Integrator (`integrate`), with the wrench held over the step (a zero-order hold, as from a
/// digital controller): the attitude advances on SO(3) by the exact exponential of the mean body
/// rate, R+ = R Exp(h (omega + omega+_pred) / 2), omega+_pred from an Euler step of eq. (3);
/// the linear and angular momenta in F_W, m R v and R I omega, then advance by the trapezoid of
/// the applied wrench rotated into F_W (gravity exactly), and v+, omega+ are read back in F_B.
/// It is second-order accurate (global error O(h^2); the tests measure the order), conserves
/// both momenta exactly under zero wrench, and R stays a rotation to rounding (it is only ever
/// multiplied by Exp(.)).
class RigidBody {
 public:
  /// Throws std::invalid_argument for invalid parameters (RigidBodyParams::validate).
  explicit RigidBody(const RigidBodyParams& params = {}) : params_(params) {
    params_.validate();
    inertia_ = params_.inertia_diagonal;
    inverse_inertia_ = inertia_.cwiseInverse();
    inverse_mass_ = 1.0 / params_.mass;
  }

  /// The parameters given at construction.
  const RigidBodyParams& params() const { return params_; }

  /// C(t) t of eq. (4): [m omega x v; omega x (I omega)]. Eq. (4) as printed has [omega]_x
  /// without m in the top-left block; Newton's law in a rotating frame, m (dv/dt + omega x v) = f,
  /// needs m [omega]_x, which is what this implements.
  Vector6d coriolis_wrench(const Eigen::Vector3d& v, const Eigen::Vector3d& omega) const {
    Vector6d c;
    c.head<3>() = params_.mass * omega.cross(v);
    c.tail<3>() = omega.cross(inertia_.cwiseProduct(omega));  // = -[I omega]_x omega
    return c;
  }

  /// m g of eq. (3): gravity as a wrench in F_B, [m |g| R_B^T z_W; 0]. It sits on the left of
  /// eq. (3), so hovering needs w_c = m g.
  Vector6d gravity_wrench(const Eigen::Matrix3d& r_b) const {
    Vector6d g = Vector6d::Zero();
    g.head<3>() = (params_.mass * params_.gravity) * r_b.row(2).transpose();  // R^T z_W
    return g;
  }

  /// dt/dt from eq. (3): J^{-1} (w_c + w_ext - C(t) t - m g).
  Vector6d twist_derivative(const RigidBodyState& x, const Vector6d& w_c,
                            const Vector6d& w_ext) const {
    return twist_derivative(x.attitude, x.linear_velocity, x.angular_velocity, w_c + w_ext);
  }

  /// Eq. (3) solved for the twist rate, from the attitude, the twist and the total wrench.
  Vector6d twist_derivative(const Eigen::Matrix3d& r_b, const Eigen::Vector3d& v,
                            const Eigen::Vector3d& omega, const Vector6d& w_total) const {
    Vector6d d;
    const Eigen::Vector3d g_b = params_.gravity * r_b.row(2).transpose();
    d.head<3>() = inverse_mass_ * w_total.head<3>() - omega.cross(v) - g_b;
    d.tail<3>() = inverse_inertia_.cwiseProduct(w_total.tail<3>() -
                                                omega.cross(inertia_.cwiseProduct(omega)));
    return d;
  }

  /// Advances x by dt under w_c and w_ext held constant, eqs. (1)-(3) (see the class comment).
  void integrate(RigidBodyState& x, const Vector6d& w_c, const Vector6d& w_ext, double dt) const {
    // Read by halves, as the controller writes them (see ImpedanceController::wrench).
    const Eigen::Vector3d f = w_c.head<3>() + w_ext.head<3>();
    const Eigen::Vector3d tau = w_c.tail<3>() + w_ext.tail<3>();
    const Eigen::Matrix3d& r0 = x.attitude;  // overwritten last
    const Eigen::Vector3d v0 = x.linear_velocity;
    const Eigen::Vector3d omega0 = x.angular_velocity;
    const Eigen::Vector3d l0 = inertia_.cwiseProduct(omega0);  // I omega, in F_B

    // Predictor for the end rate (Euler's equation, eq. 3 lower half), then eq. (2) with the
    // mean rate: a second-order accurate attitude, R1 = R0 E.
    const Eigen::Vector3d omega1p =
        omega0 + dt * inverse_inertia_.cwiseProduct(tau - omega0.cross(l0));
    const Eigen::Matrix3d e = so3::exp((0.5 * dt) * (omega0 + omega1p));
    const Eigen::Matrix3d r1 = detail::mul(r0, e);

    // Momenta in F_W change only by the applied wrench, by the trapezoid over the step:
    //   m R1 v1 = m R0 v0 + h/2 (R0 + R1) f - m g h z_W,  R1 I w1 = R0 I w0 + h/2 (R0 + R1) tau.
    // Read in F_B (R1^T R0 = E^T) they need no product with R0 or R1.
    const double c = 0.5 * dt * inverse_mass_;
    const Eigen::Vector3d cf = c * f;
    x.linear_velocity = detail::transpose_mul(e, Eigen::Vector3d(v0 + cf)) + cf -
                        (dt * params_.gravity) * r1.row(2).transpose();
    const Eigen::Vector3d half_tau = (0.5 * dt) * tau;
    x.angular_velocity = inverse_inertia_.cwiseProduct(
        detail::transpose_mul(e, Eigen::Vector3d(l0 + half_tau)) + half_tau);
    // Eq. (1) by the trapezoid: r1 = r0 + h/2 (R0 v0 + R1 v1) = r0 + h/2 R0 (v0 + E v1).
    x.position +=
        (0.5 * dt) * detail::mul(r0, Eigen::Vector3d(v0 + detail::mul(e, x.linear_velocity)));
    x.attitude = r1;
  }

 private:
  RigidBodyParams params_;
  Eigen::Vector3d inertia_;
  Eigen::Vector3d inverse_inertia_;
  double inverse_mass_ = 1.0;
};

}  // namespace amppi
