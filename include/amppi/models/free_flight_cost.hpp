// FreeFlightCost: the free-flight objective of Table II, the pose cost of eq. (17) toward a goal
// pose, with optional twist and input terms for settling; a TermCost over FreeFlightState.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string_view>

#include "amppi/control/types.hpp"
#include "amppi/costs/pose.hpp"
#include "amppi/costs/term_cost.hpp"
#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_batch.hpp"

namespace amppi {

/// Q_v |v|^2 + Q_omega |omega|^2 on the AM's twist (F_B): makes "at the goal" mean "at rest at
/// the goal" within the horizon, so the plan brakes in time instead of overshooting.
struct TwistCost {
  static constexpr std::string_view name = "twist";  ///< Its name in a TermCost.
  double linear_weight = 1.0;                        ///< Q_v, the weight of |v|^2
  double angular_weight = 0.5;                       ///< Q_omega, the weight of |omega|^2
  /// The cost of x's twist.
  double operator()(const RigidBodyState& x) const {
    const Eigen::Vector3d& v = x.linear_velocity;
    const Eigen::Vector3d& w = x.angular_velocity;
    return linear_weight * (v.x() * v.x() + v.y() * v.y() + v.z() * v.z()) +
           angular_weight * (w.x() * w.x() + w.y() * w.y() + w.z() * w.z());
  }
  /// The cost of x.body's twist.
  template <class State>
  requires requires(const State& s) {
    { s.body } -> std::convertible_to<const RigidBodyState&>;
  }
  double operator()(const State& x) const { return (*this)(x.body); }
};

/// sum_i q_i a_r,i^2: a stage-only penalty on the sampled reference acceleration.
struct ReferenceAccelerationCost {
  static constexpr std::string_view name = "reference_acceleration";  ///< Its name in a TermCost.
  Vector6d weights = Vector6d::Zero();  ///< q_i, one per entry of a_r; zero (off) by default.
  /// The stage cost of the input a_r (x and t unused).
  template <class State>
  double operator()(const State& /*x*/, const Vector6d& a_r, double /*t*/) const {
    return weights.dot(a_r.cwiseAbs2());
  }
};

/// Terms: "pose" (eq. 17, Q_pos = 20, Q_att = 10 from Table II), "twist",
/// "reference_acceleration" (off by default). Stage weights 1, terminal weights 0 except the pose
/// and twist, weighted `terminal_weight` times at the end of the horizon.
class FreeFlightCost
    : public TermCost<FreeFlightState, PoseCost, TwistCost, ReferenceAccelerationCost> {
 public:
  FreeFlightCost() : FreeFlightCost(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()) {}

  /// Goal pose q* = (goal_position in F_W, goal_attitude body to world); `terminal_weight` is
  /// the terminal weight of the pose and twist terms.
  FreeFlightCost(const Eigen::Vector3d& goal_position, const Eigen::Matrix3d& goal_attitude,
                 double terminal_weight = 10.0) {
    set_goal(goal_position, goal_attitude);
    terminal_weights[index("pose")] = terminal_weight;
    terminal_weights[index("twist")] = terminal_weight;
  }

  /// q* of eq. (17).
  void set_goal(const Eigen::Vector3d& goal_position, const Eigen::Matrix3d& goal_attitude) {
    pose().goal_position = goal_position;
    pose().goal_attitude = goal_attitude;
  }

  /// The "pose" term.
  PoseCost& pose() { return term<PoseCost>(); }
  /// The "pose" term, const.
  const PoseCost& pose() const { return term<PoseCost>(); }
  /// The "twist" term.
  TwistCost& twist() { return term<TwistCost>(); }
  /// The "twist" term, const.
  const TwistCost& twist() const { return term<TwistCost>(); }
  /// The "reference_acceleration" term.
  ReferenceAccelerationCost& reference_acceleration() { return term<ReferenceAccelerationCost>(); }
  /// The "reference_acceleration" term, const.
  const ReferenceAccelerationCost& reference_acceleration() const {
    return term<ReferenceAccelerationCost>();
  }

  using TermCost::stage;  // the stage cost of one state

  /// The stage cost of every lane of a FreeFlightModel::Batch (amppi::BatchCostFor): lane l is
  /// stage(x_l, *a_r[l], t) for x_l lane l's state, to the bit. The pose and twist terms are the
  /// scalar formulas in lane arithmetic, in the same order (PoseCost::position_term,
  /// so3::angle_between, TwistCost); the square root and atan2 of the angle go lane by lane, and
  /// the input term is the scalar term itself. tests/models/free_flight_batch_test.cpp holds
  /// the two together: a change to a term's formula must be made here too.
  std::array<double, FreeFlightModel::Batch::lanes> stage(
      const FreeFlightModel::Batch& batch,
      const std::array<const Vector6d*, FreeFlightModel::Batch::lanes>& a_r, double t) const {
    constexpr int lanes = FreeFlightModel::Batch::lanes;
    using L = Lanes<lanes>;
    using V = FreeFlightModel::Batch::LaneVector3;
    static_assert(names[0] == PoseCost::name && names[1] == TwistCost::name &&
                  names[2] == ReferenceAccelerationCost::name);
    L pose_value = L::broadcast(0.0);
    if (stage_weights[0] != 0.0) {
      const PoseCost& p = pose();
      const V goal_position{
          L::broadcast(p.goal_position.x()), L::broadcast(p.goal_position.y()),
          L::broadcast(p.goal_position.z())};
      const L position =
          p.position_weight * batch_detail::squared_norm(batch.position() - goal_position);
      // D = R*^T R_B, as so3::angle_between.
      FreeFlightModel::Batch::LaneMatrix3 goal;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) goal.m[i][j] = L::broadcast(p.goal_attitude(i, j));
      }
      const auto d = batch_detail::transpose_mul(goal, batch.attitude());
      const V vee_d{0.5 * (d.m[2][1] - d.m[1][2]), 0.5 * (d.m[0][2] - d.m[2][0]),
                    0.5 * (d.m[1][0] - d.m[0][1])};
      const L sine_squared = batch_detail::squared_norm(vee_d);
      const L cosine = 0.5 * (((d.m[0][0] + d.m[1][1]) + d.m[2][2]) - 1.0);
      L attitude;
      for (int l = 0; l < lanes; ++l) {
        const double angle = so3::atan2_upper(std::sqrt(sine_squared.get(l)), cosine.get(l));
        attitude.set(l, p.attitude_weight * angle * angle);
      }
      pose_value = position + attitude;
    }
    L twist_value = L::broadcast(0.0);
    if (stage_weights[1] != 0.0) {
      const TwistCost& w = twist();
      twist_value = w.linear_weight * batch_detail::squared_norm(batch.linear_velocity()) +
                    w.angular_weight * batch_detail::squared_norm(batch.angular_velocity());
    }
    // The sum as TermCost::stage folds it: ((0 + pose) + twist) + input, zero weights skipped.
    std::array<double, lanes> out;
    for (int l = 0; l < lanes; ++l) {
      double sum = 0.0 + (stage_weights[0] == 0.0 ? 0.0 : stage_weights[0] * pose_value.get(l));
      sum = sum + (stage_weights[1] == 0.0 ? 0.0 : stage_weights[1] * twist_value.get(l));
      sum = sum + (stage_weights[2] == 0.0
                       ? 0.0
                       : stage_weights[2] * reference_acceleration()(batch, *a_r[l], t));
      out[static_cast<std::size_t>(l)] = sum;
    }
    return out;
  }
};

}  // namespace amppi
