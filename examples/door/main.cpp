// The paper's door experiment (section V-A, Figs. 5-6): approach a pose in front of the handle,
// 20 s of interaction pulling the door to o_d* = 90 deg, retreat clear of the door.
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <optional>

#include "amppi/bullet/door.hpp"
#include "amppi/costs/interaction.hpp"
#include "amppi/tasks/door_task.hpp"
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
  DoorTask door;
  nlohmann::json meta;  // the geometry, for the plots and the replay viewer
};

// The door example is configuration and reporting: make_door_task (amppi/tasks/door_task.hpp)
// builds the task; every setting it takes has its key here, with DoorTaskSettings' defaults
// (docs/tuning.md says where they depart from Table II, and why).
DoorScenario make_scenario(Config& c) {
  DoorWorldParams w;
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
  DoorTaskSettings t;
  t.distance_reference = c.get_choice("weights.door.distance_to", "gap", {"gap", "bar"}) == "gap"
                             ? DoorParams::DistanceReference::gap
                             : DoorParams::DistanceReference::bar_axis;
  w.object.distance_reference = t.distance_reference;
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

  t.start_distance = c.get<double>("task.start_distance", t.start_distance, positive());
  t.retreat_distance = c.get<double>("task.retreat_distance", t.retreat_distance, positive());
  t.interaction_duration =
      c.get<double>("task.interaction_duration", t.interaction_duration, positive());
  // o* is the door's full opening, success 5 deg short of it (the paper: 90 and 85 deg).
  const double max_deg = w.object.max_angle / kDeg;
  const double o_star = c.get<double>("task.reference_deg", max_deg, between(0.0, max_deg)) * kDeg;
  t.reference = o_star;
  t.success_angle =
      c.get<double>("task.success_deg", std::max(0.0, o_star / kDeg - 5.0), between(0.0, max_deg)) *
      kDeg;
  t.approach_max_time = c.get<double>("task.approach_max_time", t.approach_max_time, positive());
  t.retreat_max_time = c.get<double>("task.retreat_max_time", t.retreat_max_time, positive());

  // Weights (Table II, and DoorTaskSettings' departures); approach and retreat use the
  // free-flight column.
  t.free_flight = read_free_flight_weights(c);
  t.q_pos = c.get<double>("weights.door.Q_pos", t.q_pos, non_negative());
  t.q_att = c.get<double>("weights.door.Q_att", t.q_att, non_negative());
  t.q_o = c.get<double>("weights.door.Q_o", t.q_o, non_negative());
  t.object_shape = c.get_choice("weights.door.object_shape", "absolute",
                                {"absolute", "quadratic"}) == "absolute"
                       ? ObjectCost::Shape::absolute
                       : ObjectCost::Shape::quadratic;
  t.q_d = c.get<double>("weights.door.Q_d", t.q_d, non_negative());
  const bool to_gap = t.distance_reference == DoorParams::DistanceReference::gap;
  t.d_min = c.get<double>("weights.door.d_min", to_gap ? 0.015 : 0.03, non_negative());
  t.q_f = c.get<double>("weights.door.Q_f", t.q_f, non_negative());
  t.q_or = c.get<double>("weights.door.Q_or", t.q_or, non_negative());
  t.q_tilt = c.get<double>("weights.door.Q_tilt", t.q_tilt, non_negative());
  t.q_contact = c.get<double>("weights.door.Q_contact", t.q_contact, non_negative());
  t.contact_margin = c.get<double>("weights.door.contact_margin", t.contact_margin,
                                   between(0.0, InteractionState::kClearanceHorizon));
  t.q_pull = c.get<double>("weights.door.Q_pull", t.q_pull, non_negative());
  t.pull_max_force = c.get<double>("weights.door.pull_max_force", t.pull_max_force, positive());
  t.pull_band = c.get<double>("weights.door.pull_band_deg", 6.0, positive()) * kDeg;
  t.pull_rate_scale = c.get<double>("weights.door.pull_rate_scale", t.pull_rate_scale, positive());
  t.resistance_margin =
      c.get<double>("task.resistance_margin", t.resistance_margin, non_negative());
  t.linear_stiffness =
      c.get<double>("task.linear_stiffness", *t.linear_stiffness, positive());
  t.linear_damping = c.get<double>("task.linear_damping", *t.linear_damping, positive());
  if (c.get<bool>("task.learn_resistance", t.learn_resistance.has_value())) {
    t.learn_resistance = ResistanceEstimateSettings{};
  }
  t.hook_above_handle =
      c.get<double>("task.hook_above_handle", t.hook_above_handle, non_negative());
  t.hook_below_handle_top =
      c.get<double>("task.hook_below_handle_top", t.hook_below_handle_top, non_negative());
  t.approach_hook_weight =
      c.get<double>("task.approach_hook_weight", t.approach_hook_weight, non_negative());
  t.insert_tolerance = c.get<double>("task.insert_tolerance", t.insert_tolerance, positive());
  t.clear_distance = c.get<double>("task.clear_distance", t.clear_distance, positive());
  read_safety(c, w, door_task_impedance(w.impedance, t), t.safety);
  t.safety.q_envelope =
      c.get<double>("weights.door.Q_envelope", t.safety.q_envelope, non_negative());

  DoorScenario s;
  c.validated("task", [&] { s.door = make_door_task(w, t, plant); });
  const auto& d = w.object;
  s.meta = {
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
    rt.disturbances = read_disturbances(config);  // none unless disturbance.count is set
    const int log_every = config.get<int>("log.every", 1, at_least(1));
    if (finish_config(config, options, "amppi_door")) return 0;

    std::printf("door: K = %d rollouts x %d iterations x %d steps of %.3f s, %d threads, %s clock\n",
                solver.rollouts, solver.iterations, solver.steps, solver.dt, solver.threads,
                options.realtime ? "real-time" : "simulated");
    const RunRecord run = run_experiment(s.door.task, s.meta, options, solver, rt, log_every,
                                         config.resolved());
    print_timing(run);
    // Criteria (door_criteria): the door at >= 85 deg when the interaction ends; only the hook
    // touched it; the AM ends clear of the door.
    const std::vector<TaskCriterion> criteria = door_criteria(s.door, run);
    return report("door", criteria);
  });
}
