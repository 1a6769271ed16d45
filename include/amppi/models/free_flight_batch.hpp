// FreeFlightModel::Batch: the closed-loop free-flight step of eqs. (14)-(15) for W rollouts at
// once, one rollout per SIMD lane; the solver uses it in place of W scalar models.
//
// It is the scalar FreeFlightModel::step transliterated onto Lanes<W>, operation for operation in
// the same order: eq. (10) as in ImpedanceController::wrench, eqs. (1)-(4) as in
// RigidBody::integrate, eqs. (12)-(13) as in ReferenceIntegrator::step. Without fused
// multiply-adds (the portable x86-64 build) a lane gives the scalar model's result to the bit;
// where the compiler contracts a * b + c into one instruction the two may differ in the last
// bits. tests/models/free_flight_batch_test.cpp holds them together. The scalar classes stay the
// reference: a change to an equation there must be made here too, and the test says so if not.
#pragma once

#include <array>
#include <cstddef>

#include <Eigen/Core>

#include "amppi/core/lanes.hpp"
#include "amppi/core/target_clones.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight.hpp"

// The batched step is compiled for AVX2 and for the baseline in a portable build
// (AMPPI_TARGET_CLONES, amppi/core/target_clones.hpp). Measured here: ~110 ns per rollout-step
// against ~190 for baseline code and ~430 for the scalar model.

namespace amppi {

namespace batch_detail {

/// A 3-vector of lanes.
template <int W>
struct V3 {
  Lanes<W> x, y, z;
};

/// A 3x3 matrix of lanes, row-major: m[i][j] is entry (i, j).
template <int W>
struct M3 {
  Lanes<W> m[3][3];
};

template <int W>
AMPPI_LANES_INLINE V3<W> operator+(const V3<W>& a, const V3<W>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <int W>
AMPPI_LANES_INLINE V3<W> operator-(const V3<W>& a, const V3<W>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <int W>
AMPPI_LANES_INLINE V3<W> operator*(double s, const V3<W>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
/// Coefficient-wise product with a constant 3-vector (cwiseProduct).
template <int W>
AMPPI_LANES_INLINE V3<W> scale(const Eigen::Vector3d& d, const V3<W>& a) {
  return {d.x() * a.x, d.y() * a.y, d.z() * a.z};
}
/// |a|^2, summed (x^2 + y^2) + z^2 as Eigen sums a 3-vector (and as the scalar costs write it).
template <int W>
AMPPI_LANES_INLINE Lanes<W> squared_norm(const V3<W>& a) {
  return a.x * a.x + a.y * a.y + a.z * a.z;
}
/// a x b, as Eigen's cross().
template <int W>
AMPPI_LANES_INLINE V3<W> cross(const V3<W>& a, const V3<W>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
/// a b, as detail::mul.
template <int W>
AMPPI_LANES_INLINE M3<W> mul(const M3<W>& a, const M3<W>& b) {
  M3<W> c;
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      c.m[i][j] = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
    }
  }
  return c;
}
/// a^T b, as detail::transpose_mul.
template <int W>
AMPPI_LANES_INLINE M3<W> transpose_mul(const M3<W>& a, const M3<W>& b) {
  M3<W> c;
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      c.m[i][j] = a.m[0][i] * b.m[0][j] + a.m[1][i] * b.m[1][j] + a.m[2][i] * b.m[2][j];
    }
  }
  return c;
}
/// a v, as detail::mul.
template <int W>
AMPPI_LANES_INLINE V3<W> mul(const M3<W>& a, const V3<W>& v) {
  return {a.m[0][0] * v.x + a.m[0][1] * v.y + a.m[0][2] * v.z,
          a.m[1][0] * v.x + a.m[1][1] * v.y + a.m[1][2] * v.z,
          a.m[2][0] * v.x + a.m[2][1] * v.y + a.m[2][2] * v.z};
}
/// a^T v, as detail::transpose_mul.
template <int W>
AMPPI_LANES_INLINE V3<W> transpose_mul(const M3<W>& a, const V3<W>& v) {
  return {a.m[0][0] * v.x + a.m[1][0] * v.y + a.m[2][0] * v.z,
          a.m[0][1] * v.x + a.m[1][1] * v.y + a.m[2][1] * v.z,
          a.m[0][2] * v.x + a.m[1][2] * v.y + a.m[2][2] * v.z};
}

/// so3::exp lane by lane: the series branch for all lanes, the trigonometric one (scalar) for a
/// lane that turns by more than its range.
template <int W>
AMPPI_LANES_INLINE M3<W> exp(const V3<W>& phi) {
  const Lanes<W> x = squared_norm(phi);  // phi.squaredNorm()
  const Lanes<W> x2 = x * x;
  const Lanes<W> x4 = x2 * x2;
  Lanes<W> a = ((1.0 - x * (1.0 / 6.0)) + x2 * ((1.0 / 120.0) - x * (1.0 / 5040.0))) +
               x4 * (1.0 / 362880.0);
  Lanes<W> b = ((0.5 - x * (1.0 / 24.0)) + x2 * ((1.0 / 720.0) - x * (1.0 / 40320.0))) +
               x4 * (1.0 / 3628800.0);
  if (any_at_least(x, so3::detail::kSeriesAngleSquared)) {
    for (int l = 0; l < W; ++l) {
      if (x.get(l) >= so3::detail::kSeriesAngleSquared) {
        const auto c = so3::detail::rodrigues(x.get(l));
        a.set(l, c.a);
        b.set(l, c.b);
      }
    }
  }
  const Lanes<W> d = 1.0 - b * x;
  const V3<W> as{a * phi.x, a * phi.y, a * phi.z};
  const V3<W> bp{b * phi.x, b * phi.y, b * phi.z};
  M3<W> r;
  r.m[0][0] = d + bp.x * phi.x;
  r.m[1][1] = d + bp.y * phi.y;
  r.m[2][2] = d + bp.z * phi.z;
  r.m[0][1] = bp.x * phi.y - as.z;
  r.m[1][0] = bp.x * phi.y + as.z;
  r.m[0][2] = bp.x * phi.z + as.y;
  r.m[2][0] = bp.x * phi.z - as.y;
  r.m[1][2] = bp.y * phi.z - as.x;
  r.m[2][1] = bp.y * phi.z + as.x;
  return r;
}

template <int W>
AMPPI_LANES_INLINE void set_lane(V3<W>& v, int l, const Eigen::Vector3d& e) {
  v.x.set(l, e.x());
  v.y.set(l, e.y());
  v.z.set(l, e.z());
}
template <int W>
AMPPI_LANES_INLINE void set_lane(M3<W>& m, int l, const Eigen::Matrix3d& e) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m.m[i][j].set(l, e(i, j));
  }
}
template <int W>
AMPPI_LANES_INLINE Eigen::Vector3d get_lane(const V3<W>& v, int l) {
  return {v.x.get(l), v.y.get(l), v.z.get(l)};
}
template <int W>
AMPPI_LANES_INLINE Eigen::Matrix3d get_lane(const M3<W>& m, int l) {
  Eigen::Matrix3d e;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) e(i, j) = m.m[i][j].get(l);
  }
  return e;
}

}  // namespace batch_detail

/// W free-flight models stepped together, lane l under its own a_r (see the file comment).
/// Satisfies the solver's BatchModel contract: reset(x) starts every lane at x, step(u, dt)
/// advances lane l under *u[l], read(l, x) writes lane l's state.
class FreeFlightModel::Batch {
 public:
  /// Rollouts per batch: four doubles, one AVX2 register (see AMPPI_TARGET_CLONES).
  static constexpr int lanes = 4;
  using State = FreeFlightModel::State;  ///< One lane's state, as the scalar model's.
  using Input = FreeFlightModel::Input;  ///< One lane's input a_r.

  /// A batch with `model`'s parameters and external wrench.
  explicit Batch(const FreeFlightModel& model)
      : substeps_(model.params().controller_substeps),
        mass_(model.params().body.mass),
        gravity_(model.params().body.gravity),
        inertia_(model.params().body.inertia_diagonal),
        inverse_inertia_(inertia_.cwiseInverse()),
        inverse_mass_(1.0 / mass_),
        transport_feedforward_(model.params().impedance.transport_feedforward),
        external_wrench_(model.external_wrench_) {
    const Matrix6d j = ImpedanceParams::total_inertia(model.params().body);
    const Matrix6d g = j * model.params().impedance.virtual_inertia.inverse();
    gain_damping_ = g * model.params().impedance.damping;
    gain_stiffness_ = g * model.params().impedance.stiffness;
    diag_damping_ = gain_damping_.diagonal();
    diag_stiffness_ = gain_stiffness_.diagonal();
    diagonal_ = Matrix6d(gain_damping_ - Matrix6d(diag_damping_.asDiagonal())).isZero(0.0) &&
                Matrix6d(gain_stiffness_ - Matrix6d(diag_stiffness_.asDiagonal())).isZero(0.0);
    if (model.params().impedance.wrench_limit) limit_ = *model.params().impedance.wrench_limit;
    has_limit_ = model.params().impedance.wrench_limit.has_value();
  }

  /// Every lane starts from x, exactly.
  void reset(const State& x) {
    for (int l = 0; l < lanes; ++l) {
      batch_detail::set_lane(position_, l, x.body.position);
      batch_detail::set_lane(attitude_, l, x.body.attitude);
      batch_detail::set_lane(velocity_, l, x.body.linear_velocity);
      batch_detail::set_lane(rate_, l, x.body.angular_velocity);
      batch_detail::set_lane(ref_position_, l, x.reference.position);
      batch_detail::set_lane(ref_attitude_, l, x.reference.attitude);
      batch_detail::set_lane(ref_velocity_, l, x.reference.linear_velocity);
      batch_detail::set_lane(ref_rate_, l, x.reference.angular_velocity);
      for (int i = 0; i < 6; ++i) ref_acceleration_[i].set(l, x.reference.acceleration[i]);
    }
  }

  /// One planner step of length dt, lane l under *a_r[l] (eq. 15; FreeFlightModel::step).
  AMPPI_TARGET_CLONES void step(const std::array<const Input*, lanes>& a_r, double dt) {
    for (int i = 0; i < 6; ++i) {
      for (int l = 0; l < lanes; ++l) ref_acceleration_[i].set(l, (*a_r[l])[i]);
    }
    const V a_lin{ref_acceleration_[0], ref_acceleration_[1], ref_acceleration_[2]};
    const V alpha{ref_acceleration_[3], ref_acceleration_[4], ref_acceleration_[5]};
    const double h = dt / substeps_;
    for (int k = 0; k < substeps_; ++k) {
      L w[6];
      wrench(a_lin, alpha, w);
      integrate(w, h);
      reference_step(a_lin, alpha, h);
    }
  }

  /// Lane l's state x~.
  void read(int l, State& x) const {
    x.body.position = batch_detail::get_lane(position_, l);
    x.body.attitude = batch_detail::get_lane(attitude_, l);
    x.body.linear_velocity = batch_detail::get_lane(velocity_, l);
    x.body.angular_velocity = batch_detail::get_lane(rate_, l);
    x.reference.position = batch_detail::get_lane(ref_position_, l);
    x.reference.attitude = batch_detail::get_lane(ref_attitude_, l);
    x.reference.linear_velocity = batch_detail::get_lane(ref_velocity_, l);
    x.reference.angular_velocity = batch_detail::get_lane(ref_rate_, l);
    for (int i = 0; i < 6; ++i) x.reference.acceleration[i] = ref_acceleration_[i].get(l);
  }

  /// A 3-vector with one rollout per lane (component c of lane l: `c.get(l)`).
  using LaneVector3 = batch_detail::V3<lanes>;
  /// A 3x3 matrix with one rollout per lane, row-major: `m[i][j].get(l)`.
  using LaneMatrix3 = batch_detail::M3<lanes>;

  /// The AM's position r in F_W, every lane (what read() copies into x.body.position). For
  /// costs that evaluate the lanes in place (BatchCostFor).
  const LaneVector3& position() const { return position_; }
  /// The AM's attitude R_B, body to world, every lane.
  const LaneMatrix3& attitude() const { return attitude_; }
  /// The AM's linear velocity v in F_B, every lane.
  const LaneVector3& linear_velocity() const { return velocity_; }
  /// The AM's body rate omega in F_B, every lane.
  const LaneVector3& angular_velocity() const { return rate_; }

 private:
  using L = Lanes<lanes>;
  using V = LaneVector3;
  using M = LaneMatrix3;

  /// Eq. (10), as ImpedanceController::wrench with no external-wrench estimate.
  AMPPI_LANES_INLINE void wrench(const V& a_lin, const V& alpha, L (&w)[6]) const {
    using batch_detail::cross;
    using batch_detail::transpose_mul;
    const M m = transpose_mul(ref_attitude_, attitude_);  // R_{B,r}^T R_B
    const V q_r = transpose_mul(attitude_, position_ - ref_position_);
    const V q_theta{0.5 * (m.m[2][1] - m.m[1][2]), 0.5 * (m.m[0][2] - m.m[2][0]),
                    0.5 * (m.m[1][0] - m.m[0][1])};  // vee(M), eq. (9)
    const V v_ref_b = transpose_mul(attitude_, ref_velocity_);
    const V omega_ref_b = transpose_mul(m, ref_rate_);
    const V t_v = velocity_ - v_ref_b;
    const V t_omega = rate_ - omega_ref_b;
    V a_v = transpose_mul(attitude_, a_lin);
    V a_omega = transpose_mul(m, alpha);
    if (transport_feedforward_) {
      a_v = a_v - cross(rate_, v_ref_b);
      a_omega = a_omega - cross(rate_, omega_ref_b);
    }
    const V g_b{attitude_.m[2][0], attitude_.m[2][1], attitude_.m[2][2]};  // R^T z_W
    const V w_f = mass_ * (cross(rate_, velocity_) + gravity_ * g_b);
    const V w_t = cross(rate_, batch_detail::scale(inertia_, rate_));
    const L* parts[6] = {&w_f.x, &w_f.y, &w_f.z, &w_t.x, &w_t.y, &w_t.z};
    const L* a_b[6] = {&a_v.x, &a_v.y, &a_v.z, &a_omega.x, &a_omega.y, &a_omega.z};
    const L* t_e[6] = {&t_v.x, &t_v.y, &t_v.z, &t_omega.x, &t_omega.y, &t_omega.z};
    const L* q_e[6] = {&q_r.x, &q_r.y, &q_r.z, &q_theta.x, &q_theta.y, &q_theta.z};
    const double j[6] = {mass_, mass_, mass_, inertia_.x(), inertia_.y(), inertia_.z()};
    for (int i = 0; i < 6; ++i) w[i] = *parts[i] + j[i] * *a_b[i];
    // (J J_v^-1 - I) w_hat - J J_v^-1 (D_v t_e + K_v q_e), with w_hat = 0; coefficient-wise for
    // diagonal gains (Table I), as the scalar controller does.
    for (int i = 0; i < 6; ++i) {
      if (diagonal_) {
        w[i] -= diag_damping_[i] * *t_e[i] + diag_stiffness_[i] * *q_e[i];
      } else {
        L damping = gain_damping_(i, 0) * *t_e[0], stiffness = gain_stiffness_(i, 0) * *q_e[0];
        for (int c = 1; c < 6; ++c) {
          damping += gain_damping_(i, c) * *t_e[c];
          stiffness += gain_stiffness_(i, c) * *q_e[c];
        }
        w[i] -= damping + stiffness;
      }
      if (has_limit_) w[i] = clamp(w[i], -limit_[i], limit_[i]);
    }
  }

  /// Eqs. (1)-(4) over h under w_c and the external wrench, as RigidBody::integrate.
  AMPPI_LANES_INLINE void integrate(const L (&w)[6], double h) {
    using batch_detail::cross;
    using batch_detail::scale;
    const V f{w[0] + external_wrench_[0], w[1] + external_wrench_[1], w[2] + external_wrench_[2]};
    const V tau{w[3] + external_wrench_[3], w[4] + external_wrench_[4],
                w[5] + external_wrench_[5]};
    const V v0 = velocity_;
    const V omega0 = rate_;
    const V l0 = scale(inertia_, omega0);
    const V omega1p = omega0 + h * scale(inverse_inertia_, tau - cross(omega0, l0));
    const M e = batch_detail::exp((0.5 * h) * (omega0 + omega1p));
    const M r0 = attitude_;
    const M r1 = batch_detail::mul(r0, e);
    const double c = 0.5 * h * inverse_mass_;
    const V cf = c * f;
    const V g1{r1.m[2][0], r1.m[2][1], r1.m[2][2]};
    velocity_ = (batch_detail::transpose_mul(e, v0 + cf) + cf) - (h * gravity_) * g1;
    const V half_tau = (0.5 * h) * tau;
    rate_ = scale(inverse_inertia_, batch_detail::transpose_mul(e, l0 + half_tau) + half_tau);
    position_ = position_ + (0.5 * h) * batch_detail::mul(r0, v0 + batch_detail::mul(e, velocity_));
    attitude_ = r1;
  }

  /// Eqs. (12)-(13) over h under a_r, as ReferenceIntegrator::step.
  AMPPI_LANES_INLINE void reference_step(const V& a_lin, const V& alpha, double h) {
    ref_position_ = ref_position_ + (h * ref_velocity_ + (0.5 * h * h) * a_lin);
    ref_velocity_ = ref_velocity_ + h * a_lin;
    const V omega = ref_rate_;
    const V magnus = (h * omega + (0.5 * h * h) * alpha) +
                     (h * h * h * (1.0 / 12.0)) * batch_detail::cross(omega, alpha);
    ref_attitude_ = batch_detail::mul(ref_attitude_, batch_detail::exp(magnus));
    ref_rate_ = ref_rate_ + h * alpha;
  }

  int substeps_;
  double mass_, gravity_;
  Eigen::Vector3d inertia_, inverse_inertia_;
  double inverse_mass_;
  bool transport_feedforward_;
  Vector6d external_wrench_;
  Matrix6d gain_damping_, gain_stiffness_;  // J J_v^-1 D_v, J J_v^-1 K_v
  Vector6d diag_damping_, diag_stiffness_;  // their diagonals
  bool diagonal_ = false;                   // both gains diagonal
  Vector6d limit_ = Vector6d::Zero();
  bool has_limit_ = false;

  V position_, velocity_, rate_, ref_position_, ref_velocity_, ref_rate_;
  M attitude_, ref_attitude_;
  L ref_acceleration_[6];
};

}  // namespace amppi
