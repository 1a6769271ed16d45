// The free-flight legs of an interaction task (approach and retreat): the interaction cost
// reduced to Table II's free-flight column towards a goal pose (free_flight_cost), and a hover
// state with the hook tip at a given point (with_hook_at), from which tasks derive their
// waypoints from the object's geometry.
#pragma once

#include <Eigen/Core>

#include "amppi/bullet/aerial_manipulator.hpp"
#include "amppi/bullet/interaction_state.hpp"
#include "amppi/costs/interaction.hpp"

namespace amppi {

/// The free-flight column of Table II (approach and retreat), and the force weight kept on in
/// free flight: a cost that sees only the body cannot see the reference wind up while the hook
/// presses on something, so without it the pressing force grows unbounded.
struct FreeFlightWeights {
  double q_pos = 20.0;     ///< Q_pos of eq. (17)
  double q_att = 10.0;     ///< Q_att of eq. (17)
  double terminal = 10.0;  ///< eq. (17)'s weight at the horizon's last step
  double q_f = 1.0;        ///< Q_f of eq. (20) (Table II: 0)

  /// Throws std::invalid_argument naming the first weight that is not finite and >= 0 (a NaN
  /// weight makes every rollout's cost NaN, and the runtime then rejects every plan).
  void validate() const {
    for (const auto& [field, value] : {std::pair{"q_pos", q_pos}, std::pair{"q_att", q_att},
                                       std::pair{"terminal", terminal}, std::pair{"q_f", q_f}}) {
      detail::require_non_negative("FreeFlightWeights", field, value);
    }
  }
};

/// `interaction` (a TermCost with pose, force, floor and contact terms: DoorCost, ValveCost)
/// turned into the free-flight cost towards `goal`: only those four terms and the reference's
/// envelope, with the free-flight weights; the contact and envelope terms keep their settings.
template <class Cost>
Cost free_flight_cost(Cost interaction, const InteractionState& goal, const FreeFlightWeights& w) {
  Cost cost = std::move(interaction);
  for (auto& weight : cost.stage_weights) weight = 0.0;
  for (auto& weight : cost.terminal_weights) weight = 0.0;
  cost.set_weight("pose", 1.0, w.terminal);
  cost.set_weight("force", 1.0);
  cost.set_weight("floor", 1.0);
  cost.set_weight("contact", 1.0);
  cost.set_weight("envelope", 1.0);
  cost.template term<ForceCost>().weight = w.q_f;
  auto& pose = cost.template term<PoseCost>();
  pose.position_weight = w.q_pos;
  pose.attitude_weight = w.q_att;
  pose.goal_position = goal.body.position;
  pose.goal_attitude = goal.body.attitude;
  return cost;
}

/// `level` (a level hover state with the rod along x_B, such as DoorWorld::hover_state) moved
/// so that the hook tip r_EE is at `tip`, with the reference on it.
inline InteractionState with_hook_at(InteractionState level, const AerialManipulatorGeometry& g,
                                     const Eigen::Vector3d& tip) {
  const Eigen::Vector3d rod = level.body.attitude.col(0);
  level.body.position = tip - g.rod_length * rod + g.hook_length * Eigen::Vector3d::UnitZ();
  level.reference.position = level.body.position;
  return level;
}

}  // namespace amppi
