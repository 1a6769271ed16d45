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
#include "amppi/lie/small_geometry.hpp"
#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_batch.hpp"

namespace amppi {

/// Q_v |v|^2 + Q_omega |omega|^2 on the AM's twist (F_B): makes "at the goal" mean "at rest at
/// the goal" within the horizon, so the plan brakes in time instead of overshooting.
struct TwistCost {
  static constexpr std::string_view name = "twist";  ///< Its name in a TermCost.
  double linear_weight = 1.0;                        ///< Q_v, the weight of |v|^2
  double angular_weight = 0.5;                       ///< Q_omega, the weight of |omega|^2
  /// The cost of a twist (v, omega in F_B) of double or of Lanes<W>: the one implementation,
  /// which operator() runs on doubles and FreeFlightCost's batched stage on lanes.
  template <GeometryScalar T>
  AMPPI_LANES_INLINE T value(const Vec3<T>& v, const Vec3<T>& omega) const {
    return linear_weight * squared_norm(v) + angular_weight * squared_norm(omega);
  }
  /// The cost of x's twist.
  double operator()(const RigidBodyState& x) const {
    return value(vec3(x.linear_velocity), vec3(x.angular_velocity));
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
  /// scalar terms' own templates run on the lanes in place (PoseCost::value, TwistCost::value);
  /// the input term is the scalar term itself.
  std::array<double, FreeFlightModel::Batch::lanes> stage(
      const FreeFlightModel::Batch& batch,
      const std::array<const Vector6d*, FreeFlightModel::Batch::lanes>& a_r, double t) const {
    constexpr int lanes = FreeFlightModel::Batch::lanes;
    using L = Lanes<lanes>;
    static_assert(names[0] == PoseCost::name && names[1] == TwistCost::name &&
                  names[2] == ReferenceAccelerationCost::name);
    L pose_value = L::broadcast(0.0);
    if (stage_weights[0] != 0.0) pose_value = pose().value(batch.position(), batch.attitude());
    L twist_value = L::broadcast(0.0);
    if (stage_weights[1] != 0.0) {
      twist_value = twist().value(batch.linear_velocity(), batch.angular_velocity());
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
