// The valve task of paper §V-B on any valve the ValveWorld can build: fly the hook in over
// the rim (or down between two spokes), push the spokes to follow a reference o*(t, x) that
// the caller gives (the paper's alternating references, a steady turn), retreat; with the
// waypoints and the spoke reference of eq. (19) derived from the wheel's geometry, and the
// settings the sweep over randomized valves judged (ValveTaskSettings).
#pragma once

#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <optional>
#include <utility>

#include <Eigen/Core>

#include "amppi/bullet/valve.hpp"
#include "amppi/control/detail/validation.hpp"
#include "amppi/costs/interaction.hpp"
#include "amppi/tasks/free_flight_leg.hpp"
#include "amppi/tasks/interaction_task.hpp"
#include "amppi/tasks/safety.hpp"

namespace amppi {

/// The valve task's settings. The defaults are those the valve examples run with and the
/// scenario sweep judged (docs/sweeps.md); where they depart from Table II, docs/tuning.md
/// says why and what it measured.
struct ValveTaskSettings {
  /// r_o of eq. (19).
  enum class DistanceTo {
    spoke,  ///< the face of the spoke to push next (DistanceCost::Spokes)
    hub,    ///< a point on the axis (the authors' code: the valve's link frame)
    rim,    ///< the rim's centre line (ValveWorld's object_point)
  };
  /// How the hook comes in.
  enum class ApproachFrom {
    side,   ///< level, from beside the rim, 5 cm over the wheel's plane
    above,  ///< straight down between the two spokes nearest 180 deg from spoke 0
  };

  // ---- the interaction cost (ValveCost's terms) ----
  double q_pos = 0.0;     ///< Q_pos of eq. (17) (Table II)
  double q_att = 10.0;    ///< Q_att of eq. (17) (Table II), on roll and pitch only if yaw_free
  bool yaw_free = true;   ///< leave the yaw free (the authors' code); false: Table II
  double q_o = 30.0;      ///< Q_o of eq. (18) (Table II: 1)
  ObjectCost::Shape object_shape = ObjectCost::Shape::absolute;  ///< eq. (18)'s error
  DistanceTo distance_to = DistanceTo::spoke;  ///< r_o of eq. (19)
  double q_d = 100.0;     ///< Q_d of eq. (19) [1/m] (Table II)
  /// d_min of eq. (19) [m]; empty: 1.5 cm to a spoke, Table II's 8 cm to the hub or the rim.
  std::optional<double> d_min;
  double hook_height = -0.01;    ///< r_o's height over the wheel's plane [m]
  double spoke_clearance = 0.005;  ///< kept between the hook and a spoke or the rim in r_o [m]
  double q_v = 2000.0;    ///< DistanceCost::vertical_weight [1/m^2] (the authors' code)
  double q_f = 1.0;       ///< Q_f of eq. (20) [1/N^2] (Table II)
  double q_contact = 100.0;      ///< UnwantedContactCost per step, in every mode
  double q_pull = 10.0;          ///< PullCost::weight [1/N]
  double pull_max_force = 10.0;  ///< PullCost::max_force [N]
  double pull_band = 0.2;        ///< PullCost::band [rad]
  double pull_rate_scale = 0.5;  ///< PullCost::rate_scale [rad/s]
  /// The object's resistance as the planner's model takes it: the joint's friction and
  /// damping this fraction above the given ones (0.5 for values known to +-50 %), so that it
  /// plans the push for the stiffest valve it is unsure of; the plant keeps the given values.
  /// Why: a push planned for a model short of the plant's friction does not break the valve
  /// away (docs/tuning.md). 0: the model is taken as exact.
  double resistance_margin = 0.0;
  /// Learn the valve's breakaway from the plant (InteractionTask::learn_resistance): the
  /// planner's model takes the friction the plant's valve showed by holding the hook's torque
  /// without turning; empty: the model stays as given. Why: a push planned for a model whose
  /// friction is short of the plant's turns the model's valve and not the plant's, and the
  /// planner keeps planning it (docs/tuning.md).
  std::optional<ResistanceEstimateSettings> learn_resistance = ResistanceEstimateSettings{};
  FreeFlightWeights free_flight;  ///< approach and retreat (Table II's free-flight column)

  // ---- waypoints, from the wheel's geometry ----
  ApproachFrom approach_from = ApproachFrom::side;  ///< how the hook comes in
  double start_distance = 0.4;   ///< the start, that far from the insertion pose [m]
  double retreat_distance = 0.3; ///< the retreat, that far from it [m]
  /// The insertion point's distance from the axis (approach from above) [m]; empty: midway
  /// between the hub and the rim.
  std::optional<double> insert_radius;
  double insert_depth = 0.0;     ///< the insertion point below the wheel's plane [m]

  // ---- mode rules ----
  double approach_max_time = 8.0;  ///< [s]
  double retreat_max_time = 6.0;   ///< [s]

  /// The wrench bounds, the reference's envelope and the contact criterion (tasks/safety.hpp).
  TaskSafetySettings safety;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "ValveTaskSettings";
    for (const auto& [field, value] :
         {std::pair{"q_pos", q_pos}, std::pair{"q_att", q_att}, std::pair{"q_o", q_o},
          std::pair{"q_d", q_d}, std::pair{"q_v", q_v}, std::pair{"q_f", q_f},
          std::pair{"q_contact", q_contact}, std::pair{"q_pull", q_pull},
          std::pair{"spoke_clearance", spoke_clearance},
          std::pair{"resistance_margin", resistance_margin}}) {
      detail::require_non_negative(owner, field, value);
    }
    if (d_min) detail::require_non_negative(owner, "d_min", *d_min);
    if (learn_resistance) learn_resistance->validate();
    free_flight.validate();
    safety.validate();
    if (insert_radius) detail::require_positive(owner, "insert_radius", *insert_radius);
    for (const auto& [field, value] :
         {std::pair{"hook_height", hook_height}, std::pair{"insert_depth", insert_depth}}) {
      if (!std::isfinite(value)) {
        detail::fail_parameter(owner, field, detail::to_text(value), "finite");
      }
    }
    for (const auto& [field, value] :
         {std::pair{"pull_max_force", pull_max_force}, std::pair{"pull_band", pull_band},
          std::pair{"pull_rate_scale", pull_rate_scale},
          std::pair{"start_distance", start_distance},
          std::pair{"retreat_distance", retreat_distance},
          std::pair{"approach_max_time", approach_max_time},
          std::pair{"retreat_max_time", retreat_max_time}}) {
      detail::require_positive(owner, field, value);
    }
  }
};

/// o* in interaction mode, called once per controller period with the time since the
/// interaction began and the estimate [rad].
using ValveReference = std::function<double(double t_interaction, const InteractionState& x)>;

/// A valve task (make_valve_task).
using ValveTask = InteractionTask<ValveBody, ValveCost>;

/// The valve task on `world` (the planner's model; the plant too unless `plant`: model
/// mismatch), following `reference`; `interaction` is the interaction mode's rule (when the
/// turning ends: after a time, or once the caller's references are reached). Throws
/// std::invalid_argument for invalid parameters or settings.
inline ValveTask make_valve_task(ValveWorldParams world, const ValveTaskSettings& s,
                                 ValveReference reference,
                                 runtime::ModeRule<InteractionState> interaction,
                                 std::optional<ValveWorldParams> plant = std::nullopt) {
  s.validate();
  if (s.safety.wrench_limit) {
    world.impedance.wrench_limit = *s.safety.wrench_limit;
    if (plant) plant->impedance.wrench_limit = *s.safety.wrench_limit;
  }
  world.validate();
  if (plant) plant->validate();
  if (s.resistance_margin > 0.0) {  // the plant keeps the given joint, the model a stiffer one
    if (!plant) plant = world;
    world.object.friction *= 1.0 + s.resistance_margin;
    world.object.damping *= 1.0 + s.resistance_margin;
  }
  if (!reference) throw std::invalid_argument("make_valve_task: the reference is empty");
  ValveTask task;
  task.name = "valve";
  task.world = world;
  task.plant = plant;
  task.learn_resistance = s.learn_resistance;

  ValveCost interaction_cost;
  auto& pose = interaction_cost.term<PoseCost>();
  pose.position_weight = s.q_pos;
  pose.attitude_weight = s.yaw_free ? 0.0 : s.q_att;
  interaction_cost.term<TiltCost>().weight = s.yaw_free ? s.q_att : 0.0;
  auto& object = interaction_cost.term<ObjectCost>();
  object.weight = s.q_o;
  object.shape = s.object_shape;
  const bool to_hub = s.distance_to == ValveTaskSettings::DistanceTo::hub;
  const bool to_spoke = s.distance_to == ValveTaskSettings::DistanceTo::spoke;
  auto& distance = interaction_cost.term<DistanceCost>();
  distance.weight = s.q_d;
  distance.threshold = s.d_min.value_or(to_spoke ? 0.015 : 0.08);
  const auto& v = world.object;
  if (to_hub) distance.point = v.centre + Eigen::Vector3d(0.0, 0.0, s.hook_height);
  if (to_spoke) {
    const double clearance = s.spoke_clearance;
    distance.spokes = DistanceCost::Spokes{
        .centre = v.centre,
        .heading = v.heading,
        .count = v.spokes,
        .inner_radius = v.hub_radius + v.spoke_radius,
        .outer_radius = v.rim_radius - v.rim_section_radius - world.geometry.rod_radius - clearance,
        .offset = v.spoke_radius + world.geometry.rod_radius + clearance,
        .height = s.hook_height,
        .clear_height = v.rim_section_radius + world.geometry.rod_radius + clearance,
        .direction = 1};
    distance.spokes->validate();
  }
  distance.vertical_weight = s.q_v;
  interaction_cost.term<ForceCost>().weight = s.q_f;
  interaction_cost.term<UnwantedContactCost>().weight = s.q_contact;
  // Every mode's cost derives from this one, so the envelope holds in all of them.
  interaction_cost.term<ReferenceEnvelopeCost>() = s.safety.envelope(world);
  auto& pull = interaction_cost.term<PullCost>();
  pull.weight = s.q_pull;
  pull.max_force = s.pull_max_force;
  pull.band = s.pull_band;
  pull.rate_scale = s.pull_rate_scale;

  // Waypoints from the wheel's geometry. From the side: the hook 5 cm above the wheel's plane,
  // just outside the rim (the distance and vertical terms then draw it in over the rim). From
  // above: the hook comes down into the wheel between the two spokes nearest to 180 deg from
  // spoke 0, insert_radius from the hub, and leaves the same way.
  ValveWorld probe(world);
  const double insert_radius = s.insert_radius.value_or(0.5 * (v.hub_radius + v.rim_radius));
  // The insertion point lies inside the wheel, between the hub and the rim, and near its plane:
  // elsewhere the approach from above ends beside the wheel or far above or below it.
  if (!(insert_radius > v.hub_radius && insert_radius < v.rim_radius)) {
    detail::fail_parameter("ValveTaskSettings", "insert_radius", detail::to_text(insert_radius),
                           "between the hub and the rim, in (" + detail::to_text(v.hub_radius) +
                               ", " + detail::to_text(v.rim_radius) + ") m");
  }
  if (!(std::abs(s.insert_depth) <= v.rim_radius)) {
    detail::fail_parameter("ValveTaskSettings", "insert_depth", detail::to_text(s.insert_depth),
                           "within the rim's radius of the wheel's plane, |insert_depth| <= " +
                               detail::to_text(v.rim_radius) + " m");
  }
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const InteractionState level = probe.hover_state(0.0);  // level, rod along x_V
  const auto hook_at = [&](const Eigen::Vector3d& tip) {
    return with_hook_at(level, world.geometry, tip);
  };
  const int spokes = v.spokes;
  const double between_spokes =
      v.heading + std::numbers::pi * (2 * ((spokes - 1) / 2) + 1) / spokes;
  const Eigen::Vector3d inward(-std::cos(between_spokes), -std::sin(between_spokes), 0.0);
  const Eigen::Vector3d inside = v.centre - insert_radius * inward + s.insert_depth * up;
  const bool above = s.approach_from == ValveTaskSettings::ApproachFrom::above;
  task.start = above ? hook_at(inside + s.start_distance * up) : probe.hover_state(s.start_distance);
  const InteractionState approach = above ? hook_at(inside) : probe.hover_state(0.0);
  const InteractionState retreat =
      above ? hook_at(inside + s.retreat_distance * up) : probe.hover_state(s.retreat_distance);
  pose.goal_position = approach.body.position;
  pose.goal_attitude = approach.body.attitude;  // level: Q_att keeps the AM upright

  const FreeFlightWeights free_weights = s.free_flight;
  const ValveCost approach_cost = free_flight_cost(interaction_cost, approach, free_weights);
  const ValveCost retreat_cost = free_flight_cost(interaction_cost, retreat, free_weights);
  auto o_star = task.object_reference;
  auto interaction_start = std::make_shared<double>(std::nan(""));
  // The copy of interaction_cost below trips GCC's -Wmaybe-uninitialized on the disengaged
  // std::optional<DistanceCost::Spokes> inside it (GCC bug 80635, as at that struct).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
  task.cost_for_mode = [=](runtime::Mode m, double t, const InteractionState& x) {
    if (m != runtime::Mode::interaction) {
      return m == runtime::Mode::approach ? approach_cost : retreat_cost;
    }
    if (std::isnan(*interaction_start)) *interaction_start = t;
    *o_star = reference(t - *interaction_start, x);
    ValveCost cost = interaction_cost;
    cost.term<ObjectCost>().reference = *o_star;
    cost.term<PullCost>().reference = *o_star;
    // The spokes to push are those ahead in the direction o* lies in.
    auto& spokes_ahead = cost.term<DistanceCost>().spokes;
    if (spokes_ahead) spokes_ahead->direction = *o_star >= x.object_angle ? 1 : -1;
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
  Rule approach_rule{.min_time = 1.0, .max_time = s.approach_max_time, .hold_time = 0.3,
                     .criterion = near(approach, 0.02)};
  Rule retreat_rule{.min_time = 1.0, .max_time = s.retreat_max_time, .hold_time = 0.3,
                    .criterion = near(retreat, 0.1)};
  task.modes = runtime::ModeMachine<InteractionState>(approach_rule, std::move(interaction),
                                                      retreat_rule);
  return task;
}

}  // namespace amppi
