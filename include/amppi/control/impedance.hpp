// The geometric SE(3) impedance controller, eqs. (8)-(10): the command wrench that renders the
// AM's closed loop as the second-order impedance J_v, D_v, K_v about a reference state.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <optional>
#include <string>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/reference.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/control/types.hpp"
#include "amppi/lie/detail/mat3.hpp"
#include "amppi/lie/se3.hpp"
#include "amppi/lie/so3.hpp"

namespace amppi {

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
    const Eigen::Matrix3d& r_b = x.attitude;
    const Eigen::Matrix3d m = detail::transpose_mul(ref.attitude, r_b);  // R_{B,r}^T R_B
    const Eigen::Vector3d v = x.linear_velocity;
    const Eigen::Vector3d omega = x.angular_velocity;

    Vector6d q_e;  // eq. (9)
    q_e.head<3>() = detail::transpose_mul(r_b, Eigen::Vector3d(x.position - ref.position));
    q_e.tail<3>() = so3::vee(m);  // vee() takes the skew part: 1/2 (M - M^T)^vee
    const Eigen::Vector3d v_ref_b = detail::transpose_mul(r_b, ref.linear_velocity);
    const Eigen::Vector3d omega_ref_b = detail::transpose_mul(m, ref.angular_velocity);
    Vector6d t_e;
    t_e.head<3>() = v - v_ref_b;
    t_e.tail<3>() = omega - omega_ref_b;

    Vector6d a_b;  // a_r in F_B (see ImpedanceParams::transport_feedforward)
    a_b.head<3>() = detail::transpose_mul(r_b, Eigen::Vector3d(ref.acceleration.head<3>()));
    a_b.tail<3>() = detail::transpose_mul(m, Eigen::Vector3d(ref.acceleration.tail<3>()));
    if (params_.transport_feedforward) {
      a_b.head<3>() -= omega.cross(v_ref_b);
      a_b.tail<3>() -= omega.cross(omega_ref_b);
    }

    // C(t) t + m g (eqs. 3-4), written out to share the products.
    Vector6d w;
    const RigidBodyParams& bp = body_.params();
    w.head<3>() = bp.mass * (omega.cross(v) + bp.gravity * r_b.row(2).transpose());
    w.tail<3>() = omega.cross(inertia_.tail<3>().cwiseProduct(omega));
    w += inertia_.cwiseProduct(a_b);  // J a_r

    // (J J_v^-1 - I) w_hat - J J_v^-1 (D_v t_e + K_v q_e), with the products precomputed.
    if (diagonal_) {
      w -= diag_damping_.cwiseProduct(t_e) + diag_stiffness_.cwiseProduct(q_e);
      w += diag_estimate_.cwiseProduct(w_ext_estimate);
    } else {
      w -= gain_damping_ * t_e + gain_stiffness_ * q_e;
      w += gain_estimate_ * w_ext_estimate;
    }
    if (limit_) w = w.cwiseMax(-*limit_).cwiseMin(*limit_);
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
