// Newton-Euler dynamics of the aerial manipulator as a free rigid body, eqs. (1)-(4), and the
// integrator that advances it on SE(3) x R^6 under a wrench held over one controller period,
// written once over the scalar type: RigidBody::integrate on a RigidBodyState (double) and on a
// RigidBodyStateOf<Lanes<W>> (FreeFlightModel::Batch) is the same template.
#pragma once

#include <Eigen/Core>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/types.hpp"
#include "amppi/core/lanes.hpp"
#include "amppi/lie/small_geometry.hpp"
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

/// RigidBodyState over a scalar type T: double, or Lanes<W> for W bodies at once (one per lane).
/// What RigidBody::integrate's template advances.
template <class T>
struct RigidBodyStateOf {
  Vec3<T> position;          ///< r, in F_W
  Mat3<T> attitude;          ///< R_B, body to world
  Vec3<T> linear_velocity;   ///< v, in F_B
  Vec3<T> angular_velocity;  ///< omega, in F_B
};

/// x as a RigidBodyStateOf<double>.
AMPPI_LANES_INLINE RigidBodyStateOf<double> state_of(const RigidBodyState& x) {
  return {vec3(x.position), mat3(x.attitude), vec3(x.linear_velocity),
          vec3(x.angular_velocity)};
}
/// Writes s into x.
AMPPI_LANES_INLINE void assign(RigidBodyState& x, const RigidBodyStateOf<double>& s) {
  x.position = to_eigen(s.position);
  x.attitude = to_eigen(s.attitude);
  x.linear_velocity = to_eigen(s.linear_velocity);
  x.angular_velocity = to_eigen(s.angular_velocity);
}
/// Sets lane l of s to x.
template <int W>
AMPPI_LANES_INLINE void set_lane(RigidBodyStateOf<Lanes<W>>& s, int l, const RigidBodyState& x) {
  set_lane(s.position, l, x.position);
  set_lane(s.attitude, l, x.attitude);
  set_lane(s.linear_velocity, l, x.linear_velocity);
  set_lane(s.angular_velocity, l, x.angular_velocity);
}
/// Writes lane l of s into x.
template <int W>
AMPPI_LANES_INLINE void read_lane(const RigidBodyStateOf<Lanes<W>>& s, int l, RigidBodyState& x) {
  x.position = get_lane(s.position, l);
  x.attitude = get_lane(s.attitude, l);
  x.linear_velocity = get_lane(s.linear_velocity, l);
  x.angular_velocity = get_lane(s.angular_velocity, l);
}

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
    RigidBodyStateOf<double> s = state_of(x);
    integrate(s, vec6(w_c), w_ext, dt);
    assign(x, s);
  }

  /// integrate() on a state of T (double, or Lanes<W>: every lane under its own w_c, all under
  /// the same w_ext): the one implementation of the integrator, which the overload above runs
  /// with T = double.
  template <GeometryScalar T>
  AMPPI_LANES_INLINE void integrate(RigidBodyStateOf<T>& x, const Vec6<T>& w_c,
                                    const Vector6d& w_ext, double dt) const {
    const Vec6<double> ext = vec6(w_ext);
    const Vec3<T> f = w_c.linear + ext.linear;
    const Vec3<T> tau = w_c.angular + ext.angular;
    const Vec3<double> inertia = vec3(inertia_);
    const Vec3<double> inverse_inertia = vec3(inverse_inertia_);
    const Mat3<T> r0 = x.attitude;
    const Vec3<T> v0 = x.linear_velocity;
    const Vec3<T> omega0 = x.angular_velocity;
    const Vec3<T> l0 = cwise_product(inertia, omega0);  // I omega, in F_B

    // Predictor for the end rate (Euler's equation, eq. 3 lower half), then eq. (2) with the
    // mean rate: a second-order accurate attitude, R1 = R0 E.
    const Vec3<T> omega1p =
        omega0 + dt * cwise_product(inverse_inertia, tau - cross(omega0, l0));
    const Mat3<T> e = so3::exp((0.5 * dt) * (omega0 + omega1p));
    const Mat3<T> r1 = mul(r0, e);

    // Momenta in F_W change only by the applied wrench, by the trapezoid over the step:
    //   m R1 v1 = m R0 v0 + h/2 (R0 + R1) f - m g h z_W,  R1 I w1 = R0 I w0 + h/2 (R0 + R1) tau.
    // Read in F_B (R1^T R0 = E^T) they need no product with R0 or R1.
    const double c = 0.5 * dt * inverse_mass_;
    const Vec3<T> cf = c * f;
    x.linear_velocity =
        (transpose_mul(e, v0 + cf) + cf) - (dt * params_.gravity) * row(r1, 2);  // R1^T z_W
    const Vec3<T> half_tau = (0.5 * dt) * tau;
    x.angular_velocity =
        cwise_product(inverse_inertia, transpose_mul(e, l0 + half_tau) + half_tau);
    // Eq. (1) by the trapezoid: r1 = r0 + h/2 (R0 v0 + R1 v1) = r0 + h/2 R0 (v0 + E v1).
    x.position = x.position + (0.5 * dt) * mul(r0, v0 + mul(e, x.linear_velocity));
    x.attitude = r1;
  }

 private:
  RigidBodyParams params_;
  Eigen::Vector3d inertia_;
  Eigen::Vector3d inverse_inertia_;
  double inverse_mass_ = 1.0;
};

}  // namespace amppi
