// Runs one interaction experiment (door or valve) through the planning-and-control runtime:
// builds the planner and the plant from the task, logs every controller period and every plan
// to CSV, prints progress, and hands the recorded run to the task's success criteria.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <system_error>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "amppi/bullet/plant.hpp"
#include "amppi/costs/interaction.hpp"
#include "amppi/runtime/runtime.hpp"
#include "checked_file.hpp"
#include "cli.hpp"
#include "config.hpp"

namespace amppi::examples {

/// What a task (door, valve, valve with disturbances) defines.
template <class Object, class Cost>
struct InteractionTask {
  using World = InteractionWorld<Object>;
  std::string name;
  typename World::Params world;  ///< the planner's model and the plant (the same physics)
  InteractionState start;        ///< initial state of the plant (and of the reference)
  /// The planner's cost per mode; it sets *object_reference to the o* it uses (for the log).
  std::function<Cost(runtime::Mode, double t, const InteractionState&)> cost_for_mode;
  runtime::ModeMachine<InteractionState> modes;
  std::shared_ptr<double> object_reference = std::make_shared<double>(0.0);
  /// The plant's parameters where they differ from the planner's model (`plant.*` keys: model
  /// mismatch); empty: the plant is `world`.
  std::optional<typename World::Params> plant;
  /// Geometry for the plots and the replay viewer (NAME_meta.json); run_experiment adds the
  /// clock, the latency model and the configuration.
  nlohmann::json meta = nlohmann::json::object();
};

/// One logged controller period.
struct Sample {
  double time = 0.0;
  runtime::Mode mode = runtime::Mode::approach;
  InteractionState state;
  ReferenceState reference;
  double object_reference = 0.0;
  bool disturbed = false;
};

/// What a run recorded, for the task's criteria.
struct RunRecord {
  std::vector<Sample> samples;
  std::vector<runtime::PlanRecord> plans;
  runtime::RunSummary summary;
  std::vector<runtime::Transition> transitions;
};

namespace detail {

inline Eigen::Vector3d roll_pitch_yaw(const Eigen::Matrix3d& r) {
  // Z-Y-X (yaw, pitch, roll) angles: R = Rz(yaw) Ry(pitch) Rx(roll).
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

inline const char* outcome_name(runtime::PlanOutcome o) {
  switch (o) {
    case runtime::PlanOutcome::released: return "released";
    case runtime::PlanOutcome::superseded: return "superseded";
    case runtime::PlanOutcome::late: return "late";
    case runtime::PlanOutcome::rejected: return "rejected";
  }
  return "?";
}

inline std::string sibling(const std::string& csv, const std::string& suffix) {
  const auto dot = csv.rfind(".csv");
  const std::string stem = dot == std::string::npos ? csv : csv.substr(0, dot);
  return stem + suffix;
}

}  // namespace detail

/// The contact settings both tasks read: physics.contact_friction and physics.substeps.
inline void read_physics(Config& c, BulletSettings& physics) {
  physics.contact_friction =
      c.get<double>("physics.contact_friction", physics.contact_friction, non_negative());
  physics.physics_substeps = c.get<int>("physics.substeps", physics.physics_substeps, at_least(1));
}

/// The AM's settings both tasks read (the planner's model; the plant too unless plant.am.*
/// says otherwise): am.rod_length (its geometry) and am.mass (Table I: 4.4 kg).
template <class WorldParams>
void read_manipulator(Config& c, WorldParams& w) {
  w.geometry.rod_length = c.get<double>("am.rod_length", w.geometry.rod_length, positive());
  w.body.mass = c.get<double>("am.mass", w.body.mass, positive());
}

/// The plant's AM where it differs from the planner's model: plant.am.mass (a payload, a
/// battery the model does not know of).
template <class WorldParams>
void read_plant_manipulator(Config& c, WorldParams& plant) {
  plant.body.mass = c.get<double>("plant.am.mass", plant.body.mass, positive());
}

/// The AM's geometry for NAME_meta.json.
inline nlohmann::json manipulator_meta(const AerialManipulatorGeometry& g) {
  return {{"body_radius", g.body_radius}, {"body_height", g.body_height},
          {"rod_length", g.rod_length},   {"hook_length", g.hook_length},
          {"rod_radius", g.rod_radius}};
}

/// `level` (a level hover state, rod along x_B) moved so that the hook tip is at `tip`, with
/// the reference on it.
inline InteractionState with_hook_at(InteractionState level, const AerialManipulatorGeometry& g,
                                     const Eigen::Vector3d& tip) {
  const Eigen::Vector3d rod = level.body.attitude.col(0);
  level.body.position = tip - g.rod_length * rod + g.hook_length * Eigen::Vector3d::UnitZ();
  level.reference.position = level.body.position;
  return level;
}

/// The free-flight column of Table II (approach and retreat), and the force weight that we
/// keep on in free flight: a cost that sees only the body cannot see the reference wind up
/// while the hook presses on something, so without it the pressing force grows unbounded.
struct FreeFlightWeights {
  double q_pos = 20.0;     ///< Q_pos
  double q_att = 10.0;     ///< Q_att
  double terminal = 10.0;  ///< terminal weight of the pose term
  double q_f = 1.0;        ///< Q_f (Table II: 0)
};

inline FreeFlightWeights read_free_flight_weights(Config& c) {
  FreeFlightWeights w;
  w.q_pos = c.get<double>("weights.free_flight.Q_pos", w.q_pos, non_negative());
  w.q_att = c.get<double>("weights.free_flight.Q_att", w.q_att, non_negative());
  w.terminal = c.get<double>("weights.free_flight.terminal", w.terminal, non_negative());
  w.q_f = c.get<double>("weights.free_flight.Q_f", w.q_f, non_negative());
  return w;
}

/// `interaction` turned into the free-flight cost towards `goal`: only the pose, force,
/// floor and contact terms, with the free-flight weights.
template <class Cost>
Cost free_flight_cost(Cost cost, const InteractionState& goal, const FreeFlightWeights& w) {
  for (auto& weight : cost.stage_weights) weight = 0.0;
  for (auto& weight : cost.terminal_weights) weight = 0.0;
  cost.set_weight("pose", 1.0, w.terminal);
  cost.set_weight("force", 1.0);
  cost.set_weight("floor", 1.0);
  cost.set_weight("contact", 1.0);
  cost.template term<ForceCost>().weight = w.q_f;
  auto& pose = cost.template term<PoseCost>();
  pose.position_weight = w.q_pos;
  pose.attitude_weight = w.q_att;
  pose.goal_position = goal.body.position;
  pose.goal_attitude = goal.body.attitude;
  return cost;
}

/// Runs `task`; writes options.output (per controller period, every `log_every`-th), its
/// _plans.csv and _meta.json (the geometry, the clock, the latency model and the resolved
/// configuration `config_json`); returns the record.
template <class Object, class Cost>
RunRecord run_experiment(InteractionTask<Object, Cost>& task, const Options& options,
                         const SolverConfig& solver, runtime::RuntimeConfig runtime_config,
                         int log_every = 1, const nlohmann::json& config_json = {}) {
  using World = InteractionWorld<Object>;
  World model(task.world);
  BulletPlant<Object> plant(task.plant.value_or(task.world), task.start);
  // The cost of the current period, kept for the log (the task's function may be stateful,
  // so it is called once per period, by the runtime).
  Cost current_cost = task.cost_for_mode(runtime::Mode::approach, 0.0, task.start);
  runtime::Planner<World, Cost> planner(model, current_cost, solver);
  runtime::Runtime<World, Cost, BulletPlant<Object>> loop(
      planner, plant, model.controller(), task.modes,
      [&](runtime::Mode m, double t, const InteractionState& x) {
        current_cost = task.cost_for_mode(m, t, x);
        return current_cost;
      },
      runtime_config);

  RunRecord record;
  CheckedFile csv_file(options.output);
  auto& csv = csv_file.stream();
  csv << "time,mode,x,y,z,roll,pitch,yaw,ref_x,ref_y,ref_z,ref_roll,ref_pitch,ref_yaw,"
         "ee_x,ee_y,ee_z,object_angle,object_reference,hook_force,hook_contact,"
         "unwanted_contact,disturbed,wrench_fx,wrench_fy,wrench_fz,hook_fx,hook_fy,hook_fz,"
         "disturbance_fx,disturbance_fy,disturbance_fz";
  for (const auto& name : Cost::names) csv << ",cost_" << name;
  csv << "\n";
  CheckedFile plans_file(detail::sibling(options.output, "_plans.csv"));
  auto& plans_csv = plans_file.stream();
  plans_csv << "sequence,start_time,ready_time,release_time,optimization_seconds,cost,outcome\n";

  long tick = 0;
  double next_progress = 0.0;
  const Vector6d zero_input = Vector6d::Zero();
  const auto wall_start = std::chrono::steady_clock::now();
  const double duration = runtime_config.duration;
  loop.on_tick = [&](const runtime::TickRecord<InteractionState>& r) {
    const double o_star = *task.object_reference;
    record.samples.push_back({r.time, r.mode, r.estimate, r.reference, o_star, r.disturbed});
    if (tick++ % log_every == 0) {
      const auto terms = current_cost.stage_terms(r.estimate, zero_input, r.time);
      const auto& b = r.estimate.body;
      const Eigen::Vector3d rpy = detail::roll_pitch_yaw(b.attitude);
      const Eigen::Vector3d ref_rpy = detail::roll_pitch_yaw(r.reference.attitude);
      const Eigen::Vector3d& disturbance = r.disturbance;
      const Eigen::Vector3d& f = r.estimate.hook_force;
      csv << r.time << ',' << to_string(r.mode) << ',' << b.position.x() << ','
          << b.position.y() << ',' << b.position.z() << ',' << rpy.x() << ',' << rpy.y() << ','
          << rpy.z() << ',' << r.reference.position.x() << ',' << r.reference.position.y()
          << ',' << r.reference.position.z() << ',' << ref_rpy.x() << ',' << ref_rpy.y() << ','
          << ref_rpy.z() << ',' << r.estimate.end_effector.x() << ','
          << r.estimate.end_effector.y() << ',' << r.estimate.end_effector.z() << ','
          << r.estimate.object_angle << ',' << o_star << ',' << f.norm() << ','
          << r.estimate.hook_contact << ',' << r.estimate.unwanted_contact << ','
          << r.disturbed << ',' << r.wrench[0] << ',' << r.wrench[1] << ',' << r.wrench[2]
          << ',' << f.x() << ',' << f.y() << ',' << f.z() << ',' << disturbance.x() << ','
          << disturbance.y() << ',' << disturbance.z();
      for (double v : terms) csv << ',' << v;
      csv << '\n';
    }
    if (!options.quiet && r.time >= next_progress) {
      // Simulated (or real) time, the object angle in degrees as the keys and the summary
      // give it, and the wall-clock time with an estimate of what is left.
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                                        wall_start).count();
      const double left = r.time > 0.0 ? wall * (duration - r.time) / r.time : 0.0;
      std::printf("  t = %6.2f s  %-11s  angle %7.1f deg (ref %7.1f)  hook %s  plans %4zu  "
                  "[wall %5.0f s, ~%.0f s left at most]\n",
                  r.time, std::string(to_string(r.mode)).c_str(),
                  r.estimate.object_angle * 180.0 / std::numbers::pi,
                  o_star * 180.0 / std::numbers::pi,
                  r.estimate.hook_contact ? "in contact" : "free      ", record.plans.size(),
                  wall, left);
      std::fflush(stdout);
      next_progress += 2.0;
    }
  };
  loop.on_plan = [&](const runtime::PlanRecord& p) {
    record.plans.push_back(p);
    plans_csv << p.sequence << ',' << p.start_time << ',' << p.ready_time << ','
              << p.release_time << ',' << p.optimization_seconds << ',' << p.cost << ','
              << detail::outcome_name(p.outcome) << '\n';
  };

  record.summary = options.realtime ? loop.run_realtime() : loop.simulate();
  record.transitions = task.modes.transitions();
  csv_file.finish();
  plans_file.finish();
  nlohmann::json meta = task.meta;
  meta["clock"] = options.realtime ? "real-time" : "simulated";
  meta["latency_model"] =
      runtime_config.latency == runtime::Latency::fixed ? "fixed" : "measured";
  meta["solver_seed"] = solver.seed;
  meta["config"] = config_json;
  CheckedFile meta_file(detail::sibling(options.output, "_meta.json"));
  meta_file.stream() << meta.dump(2) << "\n";
  meta_file.finish();
  std::printf("%s: %.1f s %s, %d plans (%d released, %d superseded, %d late, %d rejected), "
              "log %s\n",
              task.name.c_str(), record.summary.end_time,
              options.realtime ? "in real time" : "simulated", record.summary.plans,
              record.summary.released, record.summary.superseded, record.summary.late,
              record.summary.rejected, options.output.c_str());
  return record;
}

/// Median and 95th percentile of optimization times and of release intervals, printed.
inline void print_timing(const RunRecord& r) {
  auto quantile = [](std::vector<double> v, double q) {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
  };
  std::vector<double> gaps;
  for (std::size_t i = 1; i < r.summary.release_times.size(); ++i) {
    gaps.push_back(r.summary.release_times[i] - r.summary.release_times[i - 1]);
  }
  std::printf("  optimization time: median %.4f s, 95%% %.4f s, max %.4f s\n",
              quantile(r.summary.optimization_seconds, 0.5),
              quantile(r.summary.optimization_seconds, 0.95),
              quantile(r.summary.optimization_seconds, 1.0));
  std::printf("  time between releases: median %.3f s, max %.3f s (%zu releases)\n",
              quantile(gaps, 0.5), quantile(gaps, 1.0), r.summary.release_times.size());
}

}  // namespace amppi::examples
