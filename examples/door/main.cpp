// The paper's door experiment (section V-A, Figs. 5-6): approach a pose in front of the handle,
// 20 s of interaction pulling the door to o_d* = 90 deg, retreat clear of the door.
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <optional>

#include "amppi/bullet/door.hpp"
#include "amppi/costs/interaction.hpp"
#include "cli.hpp"
#include "config.hpp"
#include "experiment.hpp"
#include "settings.hpp"

using namespace amppi;
using namespace amppi::examples;
using runtime::Mode;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct DoorScenario {
  InteractionTask<DoorBody, DoorCost> task;
  double interaction_duration = 20.0;
  double target_angle = 85.0 * kDeg;
  double clear_distance = 0.15;
};

DoorScenario make_scenario(Config& c) {
  DoorScenario s;
  auto& w = s.task.world;
  w.object.hinge_position = c.get_vector3("door.hinge_position", w.object.hinge_position);
  w.object.heading = c.get<double>("door.heading", w.object.heading);
  w.object.hinge_friction = c.get<double>("door.hinge_friction", w.object.hinge_friction, non_negative());
  w.object.hinge_damping = c.get<double>("door.hinge_damping", w.object.hinge_damping, non_negative());
  w.object.mass = c.get<double>("door.mass", w.object.mass, positive());
  w.object.handle_leg_inset =
      c.get<double>("door.handle_leg_inset", w.object.handle_leg_inset, non_negative());
  // The door's geometry (DoorParams; validate() below checks that the parts fit together).
  w.object.width = c.get<double>("door.width", w.object.width, positive());
  w.object.height = c.get<double>("door.height", w.object.height, positive());
  w.object.max_angle =
      c.get<double>("door.max_angle_deg", w.object.max_angle / kDeg, Range{0.0, 179.0, true}) *
      kDeg;
  w.object.handle_height = c.get<double>("door.handle_height", w.object.handle_height, positive());
  w.object.handle_length = c.get<double>("door.handle_length", w.object.handle_length, positive());
  w.object.handle_standoff =
      c.get<double>("door.handle_standoff", w.object.handle_standoff, positive());
  w.object.hinge_side = c.get_choice("door.hinge_side", "right", {"right", "left"}) == "left"
                            ? DoorParams::HingeSide::left
                            : DoorParams::HingeSide::right;
  read_manipulator(c, w);
  // r_o of eq. (19) in the middle of the gap behind the bar, not on the bar's axis: from the
  // axis, a hook that slipped off and hovers in front of the bar is within d_min as much as one
  // behind it, and nothing draws it back (docs/tuning.md: with eq. (18)'s square, 7 of 10 seeds
  // passed from the axis, 9 of 10 from the gap).
  const bool distance_to_gap =
      c.get_choice("weights.door.distance_to", "gap", {"gap", "bar"}) == "gap";
  w.object.distance_reference = distance_to_gap ? DoorParams::DistanceReference::gap
                                                : DoorParams::DistanceReference::bar_axis;
  read_physics(c, w.physics);
  c.validated("door", [&] { w.validate(); });
  // Model mismatch: the plant's door and AM where they differ from the planner's model.
  DoorWorldParams plant = w;
  plant.object.mass = c.get<double>("plant.door.mass", w.object.mass, positive());
  plant.object.hinge_friction =
      c.get<double>("plant.door.hinge_friction", w.object.hinge_friction, non_negative());
  plant.object.hinge_damping =
      c.get<double>("plant.door.hinge_damping", w.object.hinge_damping, non_negative());
  read_plant_manipulator(c, plant);
  c.validated("plant", [&] { plant.validate(); });
  s.task.plant = plant;

  const double start_distance = c.get<double>("task.start_distance", 0.6, positive());
  const double retreat_distance = c.get<double>("task.retreat_distance", 0.6, positive());
  s.interaction_duration = c.get<double>("task.interaction_duration", 20.0, positive());
  // o* is the door's full opening, success 5 deg short of it (the paper: 90 and 85 deg).
  const double max_deg = w.object.max_angle / kDeg;
  const double o_star = c.get<double>("task.reference_deg", max_deg, between(0.0, max_deg)) * kDeg;
  s.target_angle =
      c.get<double>("task.success_deg", std::max(0.0, o_star / kDeg - 5.0), between(0.0, max_deg)) *
      kDeg;
  const double approach_max = c.get<double>("task.approach_max_time", 8.0, positive());
  const double retreat_max = c.get<double>("task.retreat_max_time", 8.0, positive());

  // Weights (Table II); approach and retreat use the free-flight column.
  const FreeFlightWeights free_weights = read_free_flight_weights(c);
  DoorCost interaction;
  auto& pose = interaction.term<PoseCost>();
  pose.position_weight = c.get<double>("weights.door.Q_pos", 0.0, non_negative());
  pose.attitude_weight = c.get<double>("weights.door.Q_att", 0.0, non_negative());
  auto& object = interaction.term<ObjectCost>();
  object.weight = c.get<double>("weights.door.Q_o", 150.0, non_negative());
  object.reference = o_star;
  // c_o = Q_o |o - o*| (as for the valve), not eq. (18)'s square: 8 deg short of o*, the square
  // is 2.9 per step while the 1.5-3 N that moves the door against its hinge costs Q_f f^2 = 2-9,
  // and the hook rested behind the bar with the door at 82 deg (seed 4).
  const bool absolute = c.get_choice("weights.door.object_shape", "absolute",
                                     {"absolute", "quadratic"}) == "absolute";
  object.shape = absolute ? ObjectCost::Shape::absolute : ObjectCost::Shape::quadratic;
  auto& distance = interaction.term<DistanceCost>();
  distance.weight = c.get<double>("weights.door.Q_d", 100.0, non_negative());
  // Table II's 3 cm from the bar's axis; from the middle of the 4.7 cm gap, a hook pulling on
  // the bar is 1.1 cm away and one in front of it at least 5 cm.
  distance.threshold =
      c.get<double>("weights.door.d_min", distance_to_gap ? 0.015 : 0.03, non_negative());
  interaction.term<ForceCost>().weight = c.get<double>("weights.door.Q_f", 1.0, non_negative());
  interaction.term<OrthogonalityCost>().weight =
      c.get<double>("weights.door.Q_or", 100.0, non_negative());
  // Not in Table II: keeps the platform upright while the attitude is otherwise free.
  interaction.term<TiltCost>().weight = c.get<double>("weights.door.Q_tilt", 50.0, non_negative());
  // 100 per step of unwanted contact (DoorCost's default: 10; the valve example's 100): at 10,
  // rollouts that grazed the bar's top with the rod while pulling (pitch 0.1-0.3 rad, 12-20 ms)
  // cost less than what the pull gained, and 3 of 39 sweep scenes failed "only the hook
  // touched"; at 100 those three passed (docs/tuning.md).
  interaction.term<UnwantedContactCost>().weight =
      c.get<double>("weights.door.Q_contact", 100.0, non_negative());
  // Not in the paper: a near miss within 5 mm of the door counts too, in every mode. With a
  // touch alone charged, 3 of 65 sweep scenes failed "only the hook touched": the rollouts'
  // rod passed 0-2 mm over the bar's top while the body pitched nose-up in the pull (0.25 rad
  // takes the rod 7.5 mm down at the bar), and the plant, never running exactly the rollout,
  // touched it for 100-200 ms (docs/tuning.md). 0: a touch alone counts.
  interaction.term<UnwantedContactCost>().margin =
      c.get<double>("weights.door.contact_margin", 0.005,
                    between(0.0, InteractionState::kClearanceHorizon));
  // Not in Table II: charges for the pull not applied, so that a stiff hinge is worth pulling
  // before it moves (PullCost; docs/tuning.md). Q_pull = 0: the paper's cost.
  auto& pull = interaction.term<PullCost>();
  pull.weight = c.get<double>("weights.door.Q_pull", 10.0, non_negative());
  pull.max_force = c.get<double>("weights.door.pull_max_force", 10.0, positive());
  pull.band = c.get<double>("weights.door.pull_band_deg", 6.0, positive()) * kDeg;
  pull.rate_scale = c.get<double>("weights.door.pull_rate_scale", 0.3, positive());
  pull.reference = o_star;

  // Poses from the door's geometry: the hook comes level with the top of the handle and
  // passes over it into the gap between bar and panel, its tip 2.5 cm below the bar's top:
  // 4.5 mm over the upper standoff, the rod 7.5 mm over the bar (at 3 cm the rod grazed the bar
  // at seed 23). With the standoffs at the bar's ends (door.handle_leg_inset = 0) only the
  // paper's roll gets a hook behind the bar. The retreat backs off and up.
  DoorWorld probe(w);
  const auto& door = probe.object();
  const Eigen::Vector3d normal = door.normal();
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const double above = c.get<double>("task.hook_above_handle", 0.035, non_negative());
  const double below = c.get<double>("task.hook_below_handle_top", 0.025, non_negative());
  // The middle of the gap between the panel's face and the bar's surface.
  const Eigen::Vector3d gap = door.handle_top() - w.object.gap_offset() * normal;
  const Eigen::Vector3d gap_top = gap + above * up;
  const InteractionState level = probe.hover_state(0.0);  // level, rod along -normal
  const auto hook_at = [&](const Eigen::Vector3d& tip) {
    return with_hook_at(level, w.geometry, tip);
  };
  const InteractionState start = hook_at(gap_top + start_distance * normal);
  // Two waypoints: over the gap, then down into it (the rod stays clear over the bar).
  const InteractionState over_gap = hook_at(gap_top);
  const InteractionState approach = hook_at(gap - below * up);
  s.task.name = "door";
  s.task.start = start;

  const auto free_flight = [=](const InteractionState& goal) {
    return free_flight_cost(interaction, goal, free_weights);
  };
  // The approach waypoints are hook positions with millimetres to spare: the body pose cost
  // alone left the hook 1.5-4 cm off (a 0.7 deg pitch is 7 mm at the rod's end), so eq. (19)
  // measured from the waypoint, with d_min = 0, pulls the hook itself there.
  const double hook_weight = c.get<double>("task.approach_hook_weight", 100.0, non_negative());
  const auto hook_goal = [&](const InteractionState& goal) {
    return Eigen::Vector3d(goal.body.position + goal.body.attitude * w.geometry.end_effector());
  };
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
  // The retreat pose is fixed when the retreat begins: lift the hook over the handle, then
  // back off along the rod, keeping the attitude.
  auto retreat_goal = std::make_shared<std::optional<InteractionState>>();
  *s.task.object_reference = o_star;
  s.task.cost_for_mode = [=](Mode m, double, const InteractionState& x) {
    if (m == Mode::interaction) return interaction;
    if (m == Mode::approach) {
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
  const double insert_tolerance = c.get<double>("task.insert_tolerance", 0.01, positive());
  Rule approach_rule{.min_time = 1.0, .max_time = approach_max, .hold_time = 0.3,
                     // A Vector3d: an Eigen expression here would refer to dead temporaries.
                     .criterion = [goal = hook_goal(approach),
                                   insert_tolerance](const InteractionState& x, double) {
                       return (x.end_effector - goal).norm() < insert_tolerance;
                     }};
  Rule interaction_rule;
  interaction_rule.max_time = s.interaction_duration;
  Rule retreat_rule{.min_time = 1.0, .max_time = retreat_max, .hold_time = 0.3,
                    .criterion = [retreat_goal](const InteractionState& x, double) {
                      return *retreat_goal &&
                             (x.body.position - (*retreat_goal)->body.position).norm() < 0.1;
                    }};
  s.task.modes = runtime::ModeMachine<InteractionState>(approach_rule, interaction_rule, retreat_rule);

  const auto& d = w.object;
  s.task.meta = {
      {"object", "door"},
      {"hinge", {d.hinge_position.x(), d.hinge_position.y(), d.hinge_position.z()}},
      {"heading", d.heading},
      {"hinge_side", d.hinge_side == DoorParams::HingeSide::left ? "left" : "right"},
      {"width", d.width},
      {"height", d.height},
      {"thickness", d.thickness},
      {"max_angle", d.max_angle},
      {"handle",
       {{"length", d.handle_length}, {"standoff", d.handle_standoff},
        {"radius", d.handle_radius}, {"leg_radius", d.handle_leg_radius},
        {"leg_inset", d.handle_leg_inset}, {"edge_offset", d.handle_edge_offset},
        {"height", d.handle_height}}},
      {"am", manipulator_meta(w.geometry)},
      // For scripts/plot.py: the closed panel's direction from the hinge, and o_d's sense.
      {"closed_yaw", d.hinge_side == DoorParams::HingeSide::left ? d.heading + std::numbers::pi
                                                                 : d.heading},
      {"opening_sign", d.side_sign()}};
  s.clear_distance = c.get<double>("task.clear_distance", 0.15, positive());
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  return guarded_main(argv[0], [&] {
    const Options options = parse_options(
        argc, argv, "the paper's door experiment (approach, pull open to 90 deg, retreat)", "door");
    Config config = load_config(options);
    DoorScenario s = make_scenario(config);
    const SolverConfig solver = read_solver(config, 2.0, 3.0);
    runtime::RuntimeConfig rt = read_runtime(config, options.realtime);
    // Approach + interaction + retreat, each at most its timeout.
    rt.duration = config.get<double>("task.duration", 40.0, run_duration());
    const int log_every = config.get<int>("log.every", 1, at_least(1));
    config.reject_unknown_keys();

    std::printf("door: K = %d rollouts x %d iterations x %d steps of %.3f s, %d threads, %s clock\n",
                solver.rollouts, solver.iterations, solver.steps, solver.dt, solver.threads,
                options.realtime ? "real-time" : "simulated");
    const RunRecord run = run_experiment(s.task, options, solver, rt, log_every,
                                         nlohmann::json::parse(config.dump()));
    print_timing(run);

    // Criteria: the door at >= 85 deg when the interaction ends; only the hook touched it; the
    // AM ends clear of the door.
    const double end_interaction = s.task.modes.entered(Mode::retreat);
    double angle_at_end = std::nan("");
    bool unwanted = false;
    for (const auto& x : run.samples) {
      if (x.state.unwanted_contact) unwanted = true;
      if (!std::isnan(end_interaction) && x.time <= end_interaction) angle_at_end = x.state.object_angle;
    }
    const InteractionState& last = run.samples.back().state;
    const double ee_to_handle = (last.end_effector - last.object_point).norm();
    const bool clear = !last.hook_contact && !last.unwanted_contact && ee_to_handle > s.clear_distance;
    std::vector<Criterion> criteria;
    char text[160];
    if (std::isnan(s.task.modes.entered(Mode::interaction))) {
      std::snprintf(text, sizeof text, "the interaction never started (the approach did not end)");
    } else if (std::isnan(end_interaction)) {
      std::snprintf(text, sizeof text, "the interaction did not end before the run did");
    } else {
      std::snprintf(text, sizeof text, "%.1f deg at the end of interaction (t = %.2f s)",
                    angle_at_end / kDeg, end_interaction);
    }
    criteria.push_back({"door opened to >= " + std::to_string(static_cast<int>(std::lround(s.target_angle / kDeg))) + " deg",
                        !std::isnan(angle_at_end) && angle_at_end >= s.target_angle, text});
    criteria.push_back({"only the hook touched the door", !unwanted,
                        unwanted ? "the platform or rod touched the door (or the AM the floor)"
                                 : "no unwanted contact"});
    std::snprintf(text, sizeof text, "hook %.2f m from the handle at t = %.2f s, %s", ee_to_handle,
                  run.samples.back().time, last.hook_contact ? "in contact" : "no contact");
    criteria.push_back({"AM ends clear of the door", clear, text});
    return report("door", criteria);
  });
}
