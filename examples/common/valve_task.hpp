// The valve scenario shared by the valve and valve_disturbance examples (section V-B): the
// world, the Table II valve weights, approach and retreat poses, the mode rules; the reference
// o*(t, x) is the example's.
#pragma once

#include <functional>
#include <initializer_list>
#include <memory>
#include <numbers>
#include <string>

#include "amppi/bullet/valve.hpp"
#include "amppi/costs/interaction.hpp"
#include "config.hpp"
#include "experiment.hpp"

namespace amppi::examples {

using ValveTask = InteractionTask<ValveBody, ValveCost>;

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
  w.object.mass = c.get<double>("valve.mass", w.object.mass, positive());
  w.object.rim_radius = c.get<double>("valve.rim_radius", w.object.rim_radius, positive());
  w.object.spokes = c.get<int>("valve.spokes", w.object.spokes, between(3, 6));
  read_manipulator(c, w);
  read_physics(c, w.physics);
  c.validated("valve", [&] { w.validate(); });
  // Model mismatch: the plant's valve and AM where they differ from the planner's model.
  ValveWorldParams plant = w;
  plant.object.mass = c.get<double>("plant.valve.mass", w.object.mass, positive());
  plant.object.friction = c.get<double>("plant.valve.friction", w.object.friction, non_negative());
  plant.object.damping = c.get<double>("plant.valve.damping", w.object.damping, non_negative());
  read_plant_manipulator(c, plant);
  c.validated("plant", [&] { plant.validate(); });
  task.plant = plant;

  const double start_distance = c.get<double>("task.start_height", 0.4, positive());
  const double retreat_distance = c.get<double>("task.retreat_height", 0.3, positive());
  const double approach_max = c.get<double>("task.approach_max_time", 8.0, positive());
  const double retreat_max = c.get<double>("task.retreat_max_time", 6.0, positive());
  const FreeFlightWeights free_weights = read_free_flight_weights(c);

  // Table II's valve column, and where we depart from it (docs/tuning.md lists the same, with
  // the runs that measured each; every departure has its key, so the paper's value is one
  // --set away).
  ValveCost interaction_cost;
  auto& pose = interaction_cost.term<PoseCost>();
  pose.position_weight = c.get<double>("weights.valve.Q_pos", 0.0, non_negative());
  // Q_att = 10 on roll and pitch only (TiltCost), the yaw free, as in the authors' valve code
  // (its interaction pose weights are 0 on position and yaw): yawing swings the hook along the
  // rim, which is how it finds the next spoke; with the yaw held too, the AM failed to resume
  // after the second disturbance (+0.33 rad in 5 s, seed 0). yaw_free=false: Table II.
  const double q_att = c.get<double>("weights.valve.Q_att", 10.0, non_negative());
  const bool yaw_free = c.get<bool>("weights.valve.yaw_free", true);
  pose.attitude_weight = yaw_free ? 0.0 : q_att;
  interaction_cost.term<TiltCost>().weight = yaw_free ? q_att : 0.0;
  // c_o = Q_o |o - o*|, as in the authors' valve code, not eq. (18)'s square: near o* the
  // square's pull fades while pushing a spoke still costs Q_f f^2 (about 10 per step at the 3 N
  // a turn takes), so the hook hovered and the valve stopped short (0.24 rad short of the
  // third reference; 5 of 6 in 90 s with the fixes below). And Q_o = 30 (Table II: 1): at
  // Q_o = 1 what a turn gains never paid for that force and the valve was never turned
  // (0 rad in 30 s), at Q_o = 10 the hook waited between two spokes and never pushed one.
  auto& object = interaction_cost.term<ObjectCost>();
  object.weight = c.get<double>("weights.valve.Q_o", 30.0, non_negative());
  const bool absolute = c.get_choice("weights.valve.object_shape", "absolute",
                                     {"absolute", "quadratic"}) == "absolute";
  object.shape = absolute ? ObjectCost::Shape::absolute : ObjectCost::Shape::quadratic;
  const std::string distance_to =
      c.get_choice("weights.valve.distance_to", "spoke", {"spoke", "hub", "rim"});
  const bool to_hub = distance_to == "hub";
  const bool to_spoke = distance_to == "spoke";
  auto& distance = interaction_cost.term<DistanceCost>();
  distance.weight = c.get<double>("weights.valve.Q_d", 100.0, non_negative());
  distance.threshold =
      c.get<double>("weights.valve.d_min", to_spoke ? 0.015 : 0.08, non_negative());
  // r_o of eq. (19) on the face of the spoke that the hook should push next
  // (DistanceCost::Spokes: the nearest spoke ahead of the hook in the direction of o*, at the
  // hook's radius; over the rim while the hook is beside the wheel), d_min = 1.5 cm: the pull
  // holds until the hook touches the spoke. "hub": on the axis, as the authors' code measures
  // it (to the valve's link frame), d_min = 0.08 m a ball inside the 0.11 m rim: a hook could
  // hover in it between two spokes, or come down beside the rim, and not resume for seconds
  // after a lift (disturbance run: 5 of 8 seeds). "rim": to the rim's centre line
  // (ValveWorld's object_point), where d < d_min also holds above and outside the wheel.
  // Plus Q_v (z_EE - z_o)^2, Q_v = 2000 /m^2 (Table II has no such term; the authors' valve
  // code has it), which draws the hook down to the height of r_o where eq. (19) alone would
  // leave it hovering; z_o is `hook_height` below the valve plane, so that the hook reaches
  // 2 cm below the spokes' top while the rod stays 2 cm above the rim. Q_v (5 cm)^2 = Q_d 5 cm:
  // it pulls as hard as eq. (19) at a hook's length.
  const double hook_height = c.get<double>("task.hook_height", -0.01, Range{-0.05, 0.05});
  if (to_hub) distance.point = w.object.centre + Eigen::Vector3d(0.0, 0.0, hook_height);
  if (to_spoke) {
    const auto& v = w.object;
    const double clearance = c.get<double>("task.spoke_clearance", 0.005, Range{0.0, 0.05});
    distance.spokes = DistanceCost::Spokes{
        .centre = v.centre,
        .heading = v.heading,
        .count = v.spokes,
        .inner_radius = v.hub_radius + v.spoke_radius,
        .outer_radius = v.rim_radius - v.rim_section_radius - w.geometry.rod_radius - clearance,
        .offset = v.spoke_radius + w.geometry.rod_radius + clearance,
        .height = hook_height,
        .clear_height = v.rim_section_radius + w.geometry.rod_radius + clearance,
        .direction = 1};
    distance.spokes->validate();
  }
  distance.vertical_weight = c.get<double>("weights.valve.Q_v", 2000.0, non_negative());
  interaction_cost.term<ForceCost>().weight = c.get<double>("weights.valve.Q_f", 1.0, non_negative());
  // 100 per step of unwanted contact (ValveCost's default: 10; the authors charge 100 in free
  // flight), in every mode: at 10, the rod came down on the wheel after a disturbance and
  // turned it by friction, pressing ever harder (the reference 9 m below the AM) until the AM
  // slipped off and crashed.
  interaction_cost.term<UnwantedContactCost>().weight =
      c.get<double>("weights.valve.Q_contact", 100.0, non_negative());
  // Not in Table II: charges for the push on a spoke not applied, so that a valve with
  // friction is worth pushing before it turns (PullCost; docs/tuning.md). 0: the paper's cost.
  // Its largest charge, Q_pull F_max = 100 per step, must not exceed Q_contact's: at Q_pull 20,
  // F_max 15 (a 10 N push, for a 0.5 N m valve) the AM, lifted off by the paper's first
  // disturbance, came down with its rod on the rim and turned the valve by friction, which
  // the term's rate fade rewarded, until it crashed (docs/tuning.md).
  auto& pull = interaction_cost.term<PullCost>();
  pull.weight = c.get<double>("weights.valve.Q_pull", 10.0, non_negative());
  pull.max_force = c.get<double>("weights.valve.pull_max_force", 10.0, positive());
  pull.band = c.get<double>("weights.valve.pull_band", 0.2, positive());
  pull.rate_scale = c.get<double>("weights.valve.pull_rate_scale", 0.5, positive());

  // Poses from the valve's geometry. "side" (the default): the hook 5 cm above the wheel's
  // plane, just outside the rim (the distance and vertical terms then draw it in over the rim).
  // "above": the hook comes down into the wheel between the two spokes nearest to 180 deg from
  // spoke 0, `insert_radius` from the hub, from straight above, and leaves the same way.
  ValveWorld probe(w);
  // Midway between the hub and the rim (the paper's wheel: 6.5 cm).
  const double insert_radius = c.get<double>(
      "task.insert_radius", 0.5 * (w.object.hub_radius + w.object.rim_radius), positive());
  const double insert_depth = c.get<double>("task.insert_depth", 0.0, Range{-0.02, 0.05});
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const InteractionState level = probe.hover_state(0.0);  // level, rod along x_V
  const auto hook_at = [&](const Eigen::Vector3d& tip) {
    return with_hook_at(level, w.geometry, tip);
  };
  const int spokes = w.object.spokes;
  const double between_spokes =
      w.object.heading + std::numbers::pi * (2 * ((spokes - 1) / 2) + 1) / spokes;
  const Eigen::Vector3d inward(-std::cos(between_spokes), -std::sin(between_spokes), 0.0);
  const Eigen::Vector3d inside = w.object.centre - insert_radius * inward + insert_depth * up;
  const std::string approach_from = c.get_choice("task.approach_from", "side", {"side", "above"});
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
  // The copy of interaction_cost below trips GCC's -Wmaybe-uninitialized on the disengaged
  // std::optional<DistanceCost::Spokes> inside it (GCC bug 80635, as at that struct).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
  task.cost_for_mode = [=](runtime::Mode m, double t, const InteractionState& x) {
    if (m != runtime::Mode::interaction) return m == runtime::Mode::approach ? approach_cost : retreat_cost;
    if (std::isnan(*interaction_start)) *interaction_start = t;
    *o_star = reference(t - *interaction_start, x);
    ValveCost cost = interaction_cost;
    cost.term<ObjectCost>().reference = *o_star;
    cost.term<PullCost>().reference = *o_star;
    // The spokes to push are those ahead in the direction o* lies in.
    auto& spokes = cost.term<DistanceCost>().spokes;
    if (spokes) spokes->direction = *o_star >= x.object_angle ? 1 : -1;
    return cost;
  };
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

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
  const auto& v = w.object;
  task.meta = {{"object", "valve"},
               {"centre", {v.centre.x(), v.centre.y(), v.centre.z()}},
               {"heading", v.heading},
               {"radius", v.rim_radius},
               {"rim_section_radius", v.rim_section_radius},
               {"spokes", v.spokes},
               {"spoke_radius", v.spoke_radius},
               {"hub_radius", v.hub_radius},
               {"hub_height", v.hub_height},
               {"am", manipulator_meta(w.geometry)}};
  return task;
}

}  // namespace amppi::examples
