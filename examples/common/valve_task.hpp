// The valve scenario shared by the valve and valve_disturbance examples (section V-B): the
// world, the Table II valve weights, approach and retreat poses, the mode rules; the reference
// o*(t, x) is the example's.
#pragma once

#include <functional>
#include <memory>
#include <sstream>

#include "amppi/bullet/valve.hpp"
#include "amppi/costs/interaction.hpp"
#include "config.hpp"
#include "experiment.hpp"

namespace amppi::examples {

using ValveTask = InteractionTask<bullet_detail::ValveBody, ValveCost>;

/// o* in interaction mode: called once per controller period with the time since the
/// interaction began and the estimate.
using ValveReference = std::function<double(double t_interaction, const InteractionState& x)>;

/// Builds the valve task from `c`; `interaction` is the interaction mode's rule (its end).
inline ValveTask make_valve_task(Config& c, const std::string& name, ValveReference reference,
                                 runtime::ModeRule<InteractionState> interaction) {
  ValveTask task;
  task.name = name;
  auto& w = task.world;
  w.object.centre = c.get_vector3("valve.centre", w.object.centre);
  w.object.heading = c.get<double>("valve.heading", w.object.heading);
  // Smaller than ValveParams' default: the paper's valve has "small friction", and with
  // Q_f = 1 a valve that needs 3 N to turn costs the planner more than turning it gains.
  w.object.friction = c.get<double>("valve.friction", 0.05, non_negative());
  w.object.damping = c.get<double>("valve.damping", w.object.damping, non_negative());
  read_physics(c, w.physics);
  c.validated("valve", [&] { w.validate(); });

  const double start_distance = c.get<double>("task.start_height", 0.4, positive());
  const double retreat_distance = c.get<double>("task.retreat_height", 0.3, positive());
  const double approach_max = c.get<double>("task.approach_max_time", 8.0, positive());
  const double retreat_max = c.get<double>("task.retreat_max_time", 6.0, positive());
  const FreeFlightWeights free_weights = read_free_flight_weights(c);

  ValveCost interaction_cost;
  auto& pose = interaction_cost.term<PoseCost>();
  pose.position_weight = c.get<double>("weights.valve.Q_pos", 0.0, non_negative());
  pose.attitude_weight = c.get<double>("weights.valve.Q_att", 10.0, non_negative());
  // Table II has Q_o = 1. In our Bullet valve the attitude term's spread over the rollouts
  // then drowns what a small turn gains, and the valve is never turned (measured: 0 rad in
  // 30 s); Q_o = 30 turns it 6 rad in about 3 s.
  interaction_cost.term<ObjectCost>().weight = c.get<double>("weights.valve.Q_o", 30.0, non_negative());
  auto& distance = interaction_cost.term<DistanceCost>();
  distance.weight = c.get<double>("weights.valve.Q_d", 100.0, non_negative());
  distance.threshold = c.get<double>("weights.valve.d_min", 0.08, non_negative());
  interaction_cost.term<ForceCost>().weight = c.get<double>("weights.valve.Q_f", 1.0, non_negative());

  // Poses from the valve's geometry: the hook comes down into the wheel between two spokes
  // (at 180 deg from spoke 0, `insert_radius` from the hub), from straight above, and leaves
  // the same way.
  ValveWorld probe(w);
  const double insert_radius = c.get<double>("task.insert_radius", 0.065, positive());
  const double insert_depth = c.get<double>("task.insert_depth", 0.0, Range{-0.02, 0.05});
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const InteractionState level = probe.hover_state(0.0);  // level, rod along x_V
  const auto hook_at = [&](const Eigen::Vector3d& tip) {
    return with_hook_at(level, w.geometry, tip);
  };
  const Eigen::Vector3d x_v(std::cos(w.object.heading), std::sin(w.object.heading), 0.0);
  const Eigen::Vector3d inside = w.object.centre - insert_radius * x_v + insert_depth * up;
  const std::string approach_from = c.get<std::string>("task.approach_from", "side");
  if (approach_from != "side" && approach_from != "above") {
    throw ConfigError(c.source() + ": task.approach_from = \"" + approach_from +
                      "\" (it should be \"side\" or \"above\")");
  }
  // "side": the hook level with the rim, just outside it (it turns the valve by the rim and
  // the spokes' ends); "above": down into the wheel between two spokes.
  const bool above = approach_from == "above";
  task.start = above ? hook_at(inside + start_distance * up) : probe.hover_state(start_distance);
  const InteractionState approach = above ? hook_at(inside) : probe.hover_state(0.0);
  InteractionState retreat =
      above ? hook_at(inside + retreat_distance * up) : probe.hover_state(retreat_distance);
  pose.goal_position = approach.body.position;
  pose.goal_attitude = approach.body.attitude;  // level: Q_att keeps the AM upright

  const auto free_flight = [=](const InteractionState& goal) {
    return free_flight_cost(interaction_cost, goal, free_weights);
  };
  const ValveCost approach_cost = free_flight(approach);
  const ValveCost retreat_cost = free_flight(retreat);
  auto o_star = task.object_reference;
  auto interaction_start = std::make_shared<double>(std::nan(""));
  task.cost_for_mode = [=](runtime::Mode m, double t, const InteractionState& x) {
    if (m != runtime::Mode::interaction) return m == runtime::Mode::approach ? approach_cost : retreat_cost;
    if (std::isnan(*interaction_start)) *interaction_start = t;
    *o_star = reference(t - *interaction_start, x);
    ValveCost cost = interaction_cost;
    cost.term<ObjectCost>().reference = *o_star;
    return cost;
  };

  using Rule = runtime::ModeRule<InteractionState>;
  const auto near = [](const InteractionState& goal, double tolerance) {
    return [goal, tolerance](const InteractionState& x, double) {
      return (x.body.position - goal.body.position).norm() < tolerance;
    };
  };
  Rule approach_rule{.min_time = 1.0, .max_time = approach_max, .hold_time = 0.3,
                     .criterion = near(approach, 0.02)};
  Rule retreat_rule{.min_time = 1.0, .max_time = retreat_max, .hold_time = 0.3,
                    .criterion = near(retreat, 0.1)};
  task.modes = runtime::ModeMachine<InteractionState>(approach_rule, std::move(interaction),
                                                      retreat_rule);
  std::ostringstream meta;
  meta << "{\"object\": \"valve\", \"centre\": [" << w.object.centre.x() << ", "
       << w.object.centre.y() << ", " << w.object.centre.z()
       << "], \"radius\": " << w.object.rim_radius << "}";
  task.meta_json = meta.str();
  return task;
}

}  // namespace amppi::examples
