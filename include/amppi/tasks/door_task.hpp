// The door task of paper §V-A on any door the DoorWorld can build: fly the hook over the
// handle and down into the gap behind the bar, pull the door open to o* for a fixed time,
// retreat clear of it; with every waypoint derived from the door's geometry, the settings that
// the sweep over randomized doors judged (DoorTaskSettings), and the task's criteria.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "amppi/bullet/door.hpp"
#include "amppi/control/detail/validation.hpp"
#include "amppi/costs/interaction.hpp"
#include "amppi/tasks/free_flight_leg.hpp"
#include "amppi/tasks/interaction_task.hpp"
#include "amppi/tasks/safety.hpp"

namespace amppi {

/// The door task's settings. The defaults are those the door example runs with and the
/// scenario sweep judged (docs/sweeps.md); where they depart from Table II, docs/tuning.md
/// says why and what it measured. Angles in radians.
struct DoorTaskSettings {
  // ---- the interaction cost (DoorCost's terms) ----
  double q_pos = 0.0;    ///< Q_pos of eq. (17) (Table II)
  double q_att = 0.0;    ///< Q_att of eq. (17) (Table II)
  double q_o = 150.0;    ///< Q_o of eq. (18) (Table II)
  /// eq. (18)'s error: |o - o*| (a stiff hinge is still worth pulling near o*), or the square.
  ObjectCost::Shape object_shape = ObjectCost::Shape::absolute;
  /// r_o of eq. (19): the gap behind the bar (a hook that slipped off is drawn back behind it),
  /// or the bar's axis (the paper); set into the world's DoorParams.
  DoorParams::DistanceReference distance_reference = DoorParams::DistanceReference::gap;
  double q_d = 100.0;            ///< Q_d of eq. (19) [1/m] (Table II)
  /// d_min of eq. (19) [m]; empty: 1.5 cm to the gap, Table II's 3 cm to the bar.
  std::optional<double> d_min;
  double q_f = 1.0;              ///< Q_f of eq. (20) [1/N^2] (Table II)
  double q_or = 100.0;           ///< Q_or of eq. (21) (Table II)
  double q_tilt = 50.0;          ///< TiltCost: keeps the platform upright [1/rad^2]
  double q_contact = 100.0;      ///< UnwantedContactCost per step, in every mode
  double contact_margin = 0.005; ///< UnwantedContactCost::margin [m]
  double q_pull = 10.0;          ///< PullCost::weight: pulling before the hinge gives [1/N]
  double pull_max_force = 10.0;  ///< PullCost::max_force [N]
  double pull_band = 6.0 * (std::numbers::pi / 180.0);  ///< PullCost::band (6 deg) [rad]
  double pull_rate_scale = 0.3;  ///< PullCost::rate_scale [rad/s]
  /// The object's resistance as the planner's model takes it: the hinge's friction and
  /// damping this fraction above the given ones (0.5 for values known to +-50 %), so that it
  /// plans the push for the stiffest door it is unsure of; the plant keeps the given values.
  /// Why: a push planned for a model short of the plant's friction does not break the door
  /// away (docs/tuning.md). 0: the model is taken as exact.
  double resistance_margin = 0.0;
  /// The linear block of K_v (eq. 8) the task sets on the world, planner's model and plant;
  /// empty: the world's own (Table I: 15 N/m). Twice Table I's by default. Why: at 15 N/m a
  /// 6 N pull at the handle needs the reference 0.4 m beyond the hook, which the rollouts'
  /// sampled reference (0.5 m/s^2) seldom holds, and a stiff hinge does not break away
  /// (docs/tuning.md) [N/m].
  std::optional<double> linear_stiffness = 30.0;
  /// The linear block of D_v (eq. 8) the task sets with it; empty: the world's own (Table I:
  /// 5 N s/m). 7.1 keeps Table I's damping ratio at twice its stiffness [N s/m].
  std::optional<double> linear_damping = 7.1;
  /// Learn the hinge's breakaway from the plant (InteractionTask::learn_resistance); empty (the
  /// default: the door families pass without it, and it was not swept for the door): the
  /// model stays as given.
  std::optional<ResistanceEstimateSettings> learn_resistance;
  FreeFlightWeights free_flight; ///< approach and retreat (Table II's free-flight column)

  // ---- waypoints, from the door's geometry ----
  double start_distance = 0.6;   ///< the start: the first waypoint moved this far out [m]
  double hook_above_handle = 0.035;  ///< first waypoint: the hook tip over the bar's top [m]
  /// second waypoint: the hook tip below the bar's top, in the gap (the rod stays 7.5 mm
  /// over the bar with the default geometry) [m]
  double hook_below_handle_top = 0.025;
  /// Pulls the hook itself to each waypoint (eq. 19 with d_min 0; a 0.7 deg pitch is 7 mm at
  /// the rod's end); 0: the body pose alone [1/m].
  double approach_hook_weight = 100.0;
  double retreat_distance = 0.6; ///< the retreat backs off along the rod, and up 15 cm [m]

  // ---- mode rules and criteria ----
  double approach_max_time = 8.0;      ///< [s]
  double insert_tolerance = 0.01;      ///< hook to the second waypoint that ends the approach [m]
  double interaction_duration = 20.0;  ///< the interaction's fixed time (the paper's 20 s) [s]
  double retreat_max_time = 8.0;       ///< [s]
  /// o* [rad]; empty: the door's max_angle (the paper: 90 deg).
  std::optional<double> reference;
  /// The angle that counts as opened [rad]; empty: 5 deg short of o* (the paper: 85 deg).
  std::optional<double> success_angle;
  double clear_distance = 0.15;  ///< at the end, the hook at least this far from the handle [m]

  /// The wrench bounds, the reference's envelope and the contact criterion (tasks/safety.hpp).
  TaskSafetySettings safety;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "DoorTaskSettings";
    for (const auto& [field, value] :
         {std::pair{"q_pos", q_pos}, std::pair{"q_att", q_att}, std::pair{"q_o", q_o},
          std::pair{"q_d", q_d}, std::pair{"q_f", q_f}, std::pair{"q_or", q_or},
          std::pair{"q_tilt", q_tilt}, std::pair{"q_contact", q_contact},
          std::pair{"contact_margin", contact_margin}, std::pair{"q_pull", q_pull},
          std::pair{"hook_above_handle", hook_above_handle},
          std::pair{"hook_below_handle_top", hook_below_handle_top},
          std::pair{"approach_hook_weight", approach_hook_weight},
          std::pair{"resistance_margin", resistance_margin}}) {
      detail::require_non_negative(owner, field, value);
    }
    if (d_min) detail::require_non_negative(owner, "d_min", *d_min);
    if (learn_resistance) learn_resistance->validate();
    free_flight.validate();
    safety.validate();
    if (linear_stiffness) detail::require_positive(owner, "linear_stiffness", *linear_stiffness);
    if (linear_damping) detail::require_positive(owner, "linear_damping", *linear_damping);
    if (contact_margin > InteractionState::kClearanceHorizon) {
      detail::fail_parameter(owner, "contact_margin", detail::to_text(contact_margin),
                             "<= InteractionState::kClearanceHorizon = " +
                                 detail::to_text(InteractionState::kClearanceHorizon));
    }
    for (const auto& [field, value] :
         {std::pair{"pull_max_force", pull_max_force}, std::pair{"pull_band", pull_band},
          std::pair{"pull_rate_scale", pull_rate_scale},
          std::pair{"start_distance", start_distance},
          std::pair{"retreat_distance", retreat_distance},
          std::pair{"approach_max_time", approach_max_time},
          std::pair{"insert_tolerance", insert_tolerance},
          std::pair{"interaction_duration", interaction_duration},
          std::pair{"retreat_max_time", retreat_max_time},
          std::pair{"clear_distance", clear_distance}}) {
      detail::require_positive(owner, field, value);
    }
  }
};

/// A door task built by make_door_task, with what its criteria need.
struct DoorTask {
  InteractionTask<DoorBody, DoorCost> task;  ///< what run_task runs
  double reference = std::numbers::pi / 2;   ///< o* [rad]
  double success_angle = 85.0 * (std::numbers::pi / 180.0);  ///< counts as opened [rad]
  double clear_distance = 0.15;  ///< the end's clearance from the handle [m]
  ContactCriterionSettings contact;  ///< how "only the hook touched the door" judges
};

/// `impedance` as the door task sets it on its model and plant: the settings' linear stiffness
/// and damping, and their wrench bound.
inline ImpedanceParams door_task_impedance(ImpedanceParams impedance, const DoorTaskSettings& s) {
  const Eigen::Matrix3d eye = Eigen::Matrix3d::Identity();
  if (s.linear_stiffness) impedance.stiffness.topLeftCorner<3, 3>() = *s.linear_stiffness * eye;
  if (s.linear_damping) impedance.damping.topLeftCorner<3, 3>() = *s.linear_damping * eye;
  if (s.safety.wrench_limit) impedance.wrench_limit = *s.safety.wrench_limit;
  return impedance;
}

/// The door task on `world` (the planner's model; the plant too unless `plant` is given, whose
/// door and AM may differ: model mismatch). The settings' distance reference is set into both.
/// Throws std::invalid_argument for invalid parameters or settings, or an o* or success angle
/// outside [0, max_angle].
inline DoorTask make_door_task(DoorWorldParams world, const DoorTaskSettings& s = {},
                               std::optional<DoorWorldParams> plant = std::nullopt) {
  s.validate();
  const auto set_linear_gains = [&s](DoorWorldParams& p) {
    p.impedance = door_task_impedance(p.impedance, s);
  };
  world.object.distance_reference = s.distance_reference;
  set_linear_gains(world);
  world.validate();
  if (plant) {
    plant->object.distance_reference = s.distance_reference;
    set_linear_gains(*plant);
    plant->validate();
  }
  if (s.resistance_margin > 0.0) {  // the plant keeps the given hinge, the model a stiffer one
    if (!plant) plant = world;
    world.object.hinge_friction *= 1.0 + s.resistance_margin;
    world.object.hinge_damping *= 1.0 + s.resistance_margin;
  }
  DoorTask out;
  out.task.name = "door";
  out.task.world = world;
  out.task.plant = plant;
  out.task.learn_resistance = s.learn_resistance;
  const double max_angle = world.object.max_angle;
  const double o_star = s.reference.value_or(max_angle);
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double success = s.success_angle.value_or(std::max(0.0, o_star / kDeg - 5.0) * kDeg);
  for (const auto& [field, value] :
       {std::pair{"reference", o_star}, std::pair{"success_angle", success}}) {
    if (!(value >= 0.0 && value <= max_angle)) {
      detail::fail_parameter("DoorTaskSettings", field, detail::to_text(value),
                             "in [0, the door's max_angle = " + detail::to_text(max_angle) + "]");
    }
  }
  out.reference = o_star;
  out.success_angle = success;
  out.clear_distance = s.clear_distance;
  out.contact = s.safety.contact;

  DoorWorld probe(world);
  const auto& door = probe.object();
  const Eigen::Vector3d normal = door.normal();
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  // The middle of the gap between the panel's face and the bar's surface.
  const Eigen::Vector3d gap = door.handle_top() - world.object.gap_offset() * normal;

  DoorCost interaction;
  auto& pose = interaction.term<PoseCost>();
  pose.position_weight = s.q_pos;
  pose.attitude_weight = s.q_att;
  auto& object = interaction.term<ObjectCost>();
  object.weight = s.q_o;
  object.reference = o_star;
  object.shape = s.object_shape;
  auto& distance = interaction.term<DistanceCost>();
  distance.weight = s.q_d;
  const bool to_gap = s.distance_reference == DoorParams::DistanceReference::gap;
  distance.threshold = s.d_min.value_or(to_gap ? 0.015 : 0.03);
  interaction.term<ForceCost>().weight = s.q_f;
  interaction.term<OrthogonalityCost>().weight = s.q_or;
  interaction.term<TiltCost>().weight = s.q_tilt;
  interaction.term<UnwantedContactCost>().weight = s.q_contact;
  interaction.term<UnwantedContactCost>().margin = s.contact_margin;
  auto& pull = interaction.term<PullCost>();
  pull.weight = s.q_pull;
  pull.max_force = s.pull_max_force;
  pull.band = s.pull_band;
  pull.rate_scale = s.pull_rate_scale;
  pull.reference = o_star;
  // Every mode's cost derives from this one, so the envelope holds in all of them.
  interaction.term<ReferenceEnvelopeCost>() = s.safety.envelope(world);

  // Waypoints from the door's geometry: the hook comes level with the top of the handle and
  // passes over it into the gap between bar and panel, its tip hook_below_handle_top below
  // the bar's top. The retreat backs off and up.
  const Eigen::Vector3d gap_top = gap + s.hook_above_handle * up;
  const InteractionState level = probe.hover_state(0.0);  // level, rod along -normal
  const auto hook_at = [&](const Eigen::Vector3d& tip) {
    return with_hook_at(level, world.geometry, tip);
  };
  out.task.start = hook_at(gap_top + s.start_distance * normal);
  const InteractionState over_gap = hook_at(gap_top);
  const InteractionState approach = hook_at(gap - s.hook_below_handle_top * up);

  const FreeFlightWeights free_weights = s.free_flight;
  const auto free_flight = [=](const InteractionState& goal) {
    return free_flight_cost(interaction, goal, free_weights);
  };
  const AerialManipulatorGeometry geometry = world.geometry;
  const auto hook_goal = [geometry](const InteractionState& goal) {
    return Eigen::Vector3d(goal.body.position + goal.body.attitude * geometry.end_effector());
  };
  const double hook_weight = s.approach_hook_weight;
  const auto approach_to = [=](const InteractionState& goal) {
    DoorCost cost = free_flight(goal);
    if (hook_weight > 0.0) {
      cost.set_weight("distance", 1.0);
      auto& hook = cost.term<DistanceCost>();
      hook.weight = hook_weight;
      hook.threshold = 0.0;
      hook.point = hook_goal(goal);
    }
    return cost;
  };
  const DoorCost over_gap_cost = approach_to(over_gap);
  const DoorCost approach_cost = approach_to(approach);
  const Eigen::Vector3d over_gap_hook = hook_goal(over_gap);
  auto over_gap_reached = std::make_shared<bool>(false);
  // The retreat pose is fixed when the retreat begins: back off along the rod and up,
  // keeping the attitude.
  auto retreat_goal = std::make_shared<std::optional<InteractionState>>();
  const double retreat_distance = s.retreat_distance;
  *out.task.object_reference = o_star;
  out.task.cost_for_mode = [=](runtime::Mode m, double, const InteractionState& x) {
    if (m == runtime::Mode::interaction) return interaction;
    if (m == runtime::Mode::approach) {
      if ((x.end_effector - over_gap_hook).norm() < 0.015) *over_gap_reached = true;
      return *over_gap_reached ? approach_cost : over_gap_cost;
    }
    if (!*retreat_goal) {
      InteractionState goal = x;
      goal.body.position += -retreat_distance * x.body.attitude.col(0) + 0.15 * up;
      *retreat_goal = goal;
    }
    return free_flight(**retreat_goal);
  };

  using Rule = runtime::ModeRule<InteractionState>;
  // The hook must be in the gap, not near it: judge the end-effector, to a tolerance well
  // under the gap's width.
  Rule approach_rule{.min_time = 1.0, .max_time = s.approach_max_time, .hold_time = 0.3,
                     // A Vector3d: an Eigen expression here would refer to dead temporaries.
                     .criterion = [goal = hook_goal(approach),
                                   tolerance = s.insert_tolerance](const InteractionState& x,
                                                                   double) {
                       return (x.end_effector - goal).norm() < tolerance;
                     }};
  Rule interaction_rule;
  interaction_rule.max_time = s.interaction_duration;
  Rule retreat_rule{.min_time = 1.0, .max_time = s.retreat_max_time, .hold_time = 0.3,
                    .criterion = [retreat_goal](const InteractionState& x, double) {
                      return *retreat_goal &&
                             (x.body.position - (*retreat_goal)->body.position).norm() < 0.1;
                    }};
  out.task.modes =
      runtime::ModeMachine<InteractionState>(approach_rule, interaction_rule, retreat_rule);
  return out;
}

/// The door task's criteria on a run of it: the door at least at success_angle when the
/// interaction ends; only the hook touched the door (contact_criterion: never the platform, nor
/// anything the floor, the rod no more than a graze); the AM ends clear of the door (no contact,
/// the hook clear_distance from the handle).
inline std::vector<TaskCriterion> door_criteria(const DoorTask& door, const TaskRun& run) {
  using runtime::Mode;
  constexpr double kDeg = std::numbers::pi / 180.0;
  const double end_interaction = door.task.modes.entered(Mode::retreat);
  double angle_at_end = std::nan("");
  for (const auto& x : run.samples) {
    if (!std::isnan(end_interaction) && x.time <= end_interaction) {
      angle_at_end = x.state.object_angle;
    }
  }
  std::vector<TaskCriterion> criteria;
  char text[160];
  if (std::isnan(door.task.modes.entered(Mode::interaction))) {
    std::snprintf(text, sizeof text, "the interaction never started (the approach did not end)");
  } else if (std::isnan(end_interaction)) {
    std::snprintf(text, sizeof text, "the interaction did not end before the run did");
  } else {
    std::snprintf(text, sizeof text, "%.1f deg at the end of interaction (t = %.2f s)",
                  angle_at_end / kDeg, end_interaction);
  }
  criteria.push_back(
      {"door opened to >= " +
           std::to_string(static_cast<int>(std::lround(door.success_angle / kDeg))) + " deg",
       std::isfinite(angle_at_end) && angle_at_end >= door.success_angle, text});
  criteria.push_back(contact_criterion(run, "door", door.contact));
  if (run.samples.empty()) {
    criteria.push_back({"AM ends clear of the door", false, "the run recorded nothing"});
    return criteria;
  }
  const InteractionState& last = run.samples.back().state;
  const double ee_to_handle = (last.end_effector - last.object_point).norm();
  // A distance that is not finite (a run that blew up) is never clear.
  const bool clear = !last.hook_contact && !last.unwanted_contact &&
                     std::isfinite(ee_to_handle) && ee_to_handle > door.clear_distance;
  std::snprintf(text, sizeof text, "hook %.2f m from the handle at t = %.2f s, %s", ee_to_handle,
                run.samples.back().time, last.hook_contact ? "in contact" : "no contact");
  criteria.push_back({"AM ends clear of the door", clear, text});
  return criteria;
}

}  // namespace amppi
