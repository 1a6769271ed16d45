// The geometric SE(3) impedance controller, eqs. (8)-(10): the command wrench that renders the
// AM's closed loop as the second-order impedance J_v, D_v, K_v about a reference state, written
// once over the scalar type (double for RigidBodyState, Lanes<W> for FreeFlightModel::Batch).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <optional>
#include <string>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/reference.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/control/types.hpp"
#include "amppi/core/lane_math.hpp"
#include "amppi/core/lanes.hpp"
#include "amppi/lie/se3.hpp"
#include "amppi/lie/small_geometry.hpp"
#include "amppi/lie/so3.hpp"

namespace amppi {

/// Per-axis bounds |w_c,i| <= limit_i on the command wrench, [force; torque] in F_B [N, N m], of a
/// fully-actuated platform of the paper's class, which says only that the AM is "controlled by
/// arbitrary bounded forces and torques": its omnidirectional tiltrotor hexacopter (Sec. V,
/// [21]) can hold its weight in any orientation, so it has at least m g = 43 N (Table I's 4.4 kg)
/// along every body axis: 45 N along x_B and y_B, twice the weight along z_B (90 N); and 10 N m
/// in roll and pitch, 5 N m in yaw, several times what Table I's attitude gains ask for at 0.1 rad
/// of error. A push on the hook beyond 10 N m / 0.6 m = 17 N at the end of the rod is then more
/// than the platform can hold (docs/tuning.md). Symmetric, as ImpedanceParams::wrench_limit is.
inline Vector6d fully_actuated_wrench_limit() {
  Vector6d limit;
  limit << 45.0, 45.0, 90.0, 10.0, 10.0, 5.0;
  return limit;
}

/// J_v, D_v, K_v of eq. (8), an optional bound on the command wrench, and the feedforward form.
/// The defaults are Table I: J_v = J of the default RigidBodyParams, D_v = blkdiag(5 I, 15 I),
/// K_v = blkdiag(15 I, 60 I).
struct ImpedanceParams {
  Matrix6d virtual_inertia = total_inertia(RigidBodyParams{});  ///< J_v [kg, kg m^2]
  Matrix6d damping = block_diagonal(5.0, 15.0);                 ///< D_v [N s/m, N m s/rad]
  Matrix6d stiffness = block_diagonal(15.0, 60.0);              ///< K_v [N/m, N m/rad]
  /// Symmetric per-axis bound |w_c,i| <= limit_i on the command wrench (the platform's
  /// actuation bounds), applied after eq. (10); none = unbounded.
  std::optional<Vector6d> wrench_limit;
  /// true: the feedforward is the time derivative of the reference twist as seen in F_B,
  ///   a_r,B = [R_B^T a_lin - omega x R_B^T v_r; R_B^T R_{B,r} alpha - omega x R_B^T R_{B,r}
  ///   omega_r], as in the geometric tracking controller [24] that eq. (9) follows. Then dt_e/dt of
  ///   eq. (8) is the true derivative of t_e, and a feasible reference is tracked exactly.
  /// false: eq. (10) as printed, J a_r with a_r only rotated into F_B
  ///   ([R_B^T a_lin; R_B^T R_{B,r} alpha]); a reference that turns while it moves then leaves a
  ///   tracking error of order m |omega x v| / K_v.
  bool transport_feedforward = true;

  /// Table I, with J_v = J of `body` (no external-wrench estimate is needed then, eq. 10).
  static ImpedanceParams paper(const RigidBodyParams& body = {}) {
    ImpedanceParams p;
    p.virtual_inertia = total_inertia(body);
    return p;
  }

  /// Throws std::invalid_argument unless J_v, D_v and K_v are finite and positive definite and
  /// the wrench limit, if any, is finite and positive.
  void validate() const {
    detail::require_positive_definite<6>("ImpedanceParams", "virtual_inertia", virtual_inertia);
    detail::require_positive_definite<6>("ImpedanceParams", "damping", damping);
    detail::require_positive_definite<6>("ImpedanceParams", "stiffness", stiffness);
    if (wrench_limit) {
      for (int i = 0; i < 6; ++i) {
        detail::require_positive("ImpedanceParams", "wrench_limit[" + std::to_string(i) + "]",
                                 (*wrench_limit)[i]);
      }
    }
  }

  /// J = diag[m m m Ixx Iyy Izz].
  static Matrix6d total_inertia(const RigidBodyParams& body) {
    return body.total_inertia_diagonal().asDiagonal();
  }
  /// blkdiag(linear I_3, angular I_3).
  static Matrix6d block_diagonal(double linear, double angular) {
    Vector6d d;
    d << linear, linear, linear, angular, angular, angular;
    return d.asDiagonal();
  }
};

/// Eq. (10) for a rigid body with parameters `body`. All vectors of eq. (9)-(10) are in F_B:
///   r_e     = R_B^T (r - r_r)                      (r, r_r in F_W)
///   theta_e = 1/2 (R_{B,r}^T R_B - R_B^T R_{B,r})^vee
///   v_e     = v - R_B^T v_r                        (v_r is in F_W, eq. 12b integrates it into r_r)
///   omega_e = omega - R_B^T R_{B,r} omega_r        (omega_r in the reference body frame)
/// and the feedforward a_r is rotated into F_B as described at
/// ImpedanceParams::transport_feedforward. With the true external wrench as estimate, applying w_c
/// to eq. (3) gives eq. (8) exactly.
class ImpedanceController {
 public:
  /// Precomputes the gains of eq. (10). Throws std::invalid_argument for invalid `params`
  /// (ImpedanceParams::validate) or `body` (RigidBodyParams::validate).
  ImpedanceController(const RigidBodyParams& body = {},
                      const ImpedanceParams& params = ImpedanceParams::paper())
      : body_(body), params_(params) {
    params_.validate();
    const Matrix6d j = ImpedanceParams::total_inertia(body);
    const Matrix6d g = j * params_.virtual_inertia.inverse();  // J J_v^{-1}, eq. (10)
    gain_damping_ = g * params_.damping;
    gain_stiffness_ = g * params_.stiffness;
    gain_estimate_ = g - Matrix6d::Identity();
    inertia_ = body.total_inertia_diagonal();
    const auto is_diagonal = [](const Matrix6d& m) {
      return (m - Matrix6d(m.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0;
    };
    diagonal_ =
        is_diagonal(gain_damping_) && is_diagonal(gain_stiffness_) && is_diagonal(gain_estimate_);
    diag_damping_ = gain_damping_.diagonal();
    diag_stiffness_ = gain_stiffness_.diagonal();
    diag_estimate_ = gain_estimate_.diagonal();
    if (params_.wrench_limit) limit_ = *params_.wrench_limit;
  }

  /// The impedance parameters J_v, D_v, K_v.
  const ImpedanceParams& params() const { return params_; }

  /// w saturated to params().wrench_limit (w itself when there is none): for a wrench that
  /// terms outside eq. (10) changed after wrench() bounded it.
  [[nodiscard]] Vector6d saturate(const Vector6d& w) const {
    return limit_ ? Vector6d(w.cwiseMax(-*limit_).cwiseMin(*limit_)) : w;
  }
  /// Whether w has a component at its bound of params().wrench_limit (false without one).
  [[nodiscard]] bool saturated(const Vector6d& w) const {
    if (!limit_) return false;
    return ((w.cwiseAbs() - *limit_).array() >= -1e-9 * limit_->array()).any();
  }
  /// The rigid-body model of eqs. (3)-(4) whose parameters the controller assumes.
  const RigidBody& body() const { return body_; }

  /// q_e of eq. (9), [r_e; theta_e] in F_B.
  static Vector6d pose_error(const RigidBodyState& x, const ReferenceState& ref) {
    return se3::pose_error(x.position, x.attitude, ref.position, ref.attitude);
  }

  /// t_e of eq. (9), [v_e; omega_e] in F_B (see the class comment for the frames).
  static Vector6d twist_error(const RigidBodyState& x, const ReferenceState& ref) {
    Vector6d t_e;
    t_e.head<3>() = x.linear_velocity - x.attitude.transpose() * ref.linear_velocity;
    t_e.tail<3>() =
        x.angular_velocity - x.attitude.transpose() * (ref.attitude * ref.angular_velocity);
    return t_e;
  }

  /// w_c of eq. (10), [force; torque] in F_B, saturated to params().wrench_limit if set.
  Vector6d wrench(const RigidBodyState& x, const ReferenceState& ref,
                  const Vector6d& w_ext_estimate = Vector6d::Zero()) const {
    return to_eigen(wrench(state_of(x), state_of(ref), &w_ext_estimate));
  }

  /// wrench() on states of T (double, or Lanes<W>: one body and reference per lane, all under
  /// the same estimate): the one implementation of eqs. (9)-(10), which the overload above runs
  /// with T = double. A null `w_ext_estimate` leaves the estimate's term out (for a zero
  /// estimate that term only turns a -0 entry into +0).
  template <GeometryScalar T>
  AMPPI_LANES_INLINE Vec6<T> wrench(const RigidBodyStateOf<T>& x, const ReferenceStateOf<T>& ref,
                                    const Vector6d* w_ext_estimate) const {
    using lane_math::clamp;
    const Mat3<T>& r_b = x.attitude;
    const Mat3<T> m = transpose_mul(ref.attitude, r_b);  // R_{B,r}^T R_B
    const Vec3<T>& v = x.linear_velocity;
    const Vec3<T>& omega = x.angular_velocity;

    // q_e of eq. (9); vee() takes the skew part: 1/2 (M - M^T)^vee.
    const Vec6<T> q_e{transpose_mul(r_b, x.position - ref.position), vee(m)};
    const Vec3<T> v_ref_b = transpose_mul(r_b, ref.linear_velocity);
    const Vec3<T> omega_ref_b = transpose_mul(m, ref.angular_velocity);
    const Vec6<T> t_e{v - v_ref_b, omega - omega_ref_b};  // t_e of eq. (9)

    // a_r in F_B (see ImpedanceParams::transport_feedforward).
    Vec6<T> a_b{transpose_mul(r_b, ref.acceleration.linear),
                transpose_mul(m, ref.acceleration.angular)};
    if (params_.transport_feedforward) {
      a_b.linear = a_b.linear - cross(omega, v_ref_b);
      a_b.angular = a_b.angular - cross(omega, omega_ref_b);
    }

    // C(t) t + m g (eqs. 3-4), written out to share the products, then + J a_r.
    const RigidBodyParams& bp = body_.params();
    const Vec6<double> inertia = vec6(inertia_);
    Vec6<T> w{bp.mass * (cross(omega, v) + bp.gravity * row(r_b, 2)),  // R^T z_W
              cross(omega, cwise_product(inertia.angular, omega))};
    for_each_index<6>([&](auto i) { at(w, i) = at(w, i) + at(inertia, i) * at(a_b, i); });

    // (J J_v^-1 - I) w_hat - J J_v^-1 (D_v t_e + K_v q_e), with the products precomputed:
    // coefficient-wise for diagonal gains (Table I), else each row summed column by column.
    if (diagonal_) {
      for_each_index<6>([&](auto i) {
        at(w, i) = at(w, i) - (diag_damping_[i] * at(t_e, i) + diag_stiffness_[i] * at(q_e, i));
      });
      if (w_ext_estimate) {
        for_each_index<6>(
            [&](auto i) { at(w, i) = at(w, i) + diag_estimate_[i] * (*w_ext_estimate)[i]; });
      }
    } else {
      for_each_index<6>([&](auto i) {
        T damping = gain_damping_(int(i), 0) * at(t_e, 0);
        T stiffness = gain_stiffness_(int(i), 0) * at(q_e, 0);
        for_each_index<5>([&](auto c0) {
          const int c = c0 + 1;
          damping = damping + gain_damping_(int(i), c) * at(t_e, c);
          stiffness = stiffness + gain_stiffness_(int(i), c) * at(q_e, c);
        });
        at(w, i) = at(w, i) - (damping + stiffness);
        if (w_ext_estimate) {
          double estimate = gain_estimate_(int(i), 0) * (*w_ext_estimate)[0];
          for (int c = 1; c < 6; ++c) estimate += gain_estimate_(int(i), c) * (*w_ext_estimate)[c];
          at(w, i) = at(w, i) + estimate;
        }
      });
    }
    if (limit_) {
      for_each_index<6>([&](auto i) { at(w, i) = clamp(at(w, i), -(*limit_)[i], (*limit_)[i]); });
    }
    return w;
  }

 private:
  RigidBody body_;
  ImpedanceParams params_;
  Vector6d inertia_;         // diag J
  Matrix6d gain_damping_;    // J J_v^{-1} D_v
  Matrix6d gain_stiffness_;  // J J_v^{-1} K_v
  Matrix6d gain_estimate_;   // J J_v^{-1} - I
  bool diagonal_ = false;    // all three gains diagonal (Table I): coefficient-wise products
  Vector6d diag_damping_, diag_stiffness_, diag_estimate_;  // their diagonals
  std::optional<Vector6d> limit_;
};

}  // namespace amppi
