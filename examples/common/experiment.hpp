// The examples' reporting around amppi::run_task: the CSV log of every controller period and
// every plan, the run's _meta.json, the progress line and the timing summary; and the
// configuration readers the door and valve examples share.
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
#include "amppi/tasks/free_flight_leg.hpp"
#include "amppi/tasks/interaction_task.hpp"
#include "amppi/tasks/safety.hpp"
#include "amppi/version.hpp"
#include "amppi_build_info.hpp"
#include "checked_file.hpp"
#include "cli.hpp"
#include "config.hpp"
#include "settings.hpp"
#include "stop_signals.hpp"

namespace amppi::examples {

/// A task's run as the examples record it (amppi::TaskRun).
using RunRecord = TaskRun;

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
  physics.physics_substeps = c.get<int>("physics.substeps", physics.physics_substeps,
                                        between(1, RunLimits::physics_substeps));
}

/// The AM's settings both tasks read (the planner's model; the plant too unless plant.am.*
/// says otherwise): am.rod_length (its geometry) and am.mass (Table I: 4.4 kg).
template <class WorldParams>
void read_manipulator(Config& c, WorldParams& w) {
  w.geometry.rod_length = c.get<double>("am.rod_length", w.geometry.rod_length, positive());
  w.body.mass = c.get<double>("am.mass", w.body.mass, positive());
}

/// The platform's wrench bounds (the task settings' wrench_limit, fully_actuated_wrench_limit by
/// default): controller.max_force and controller.max_torque, in F_B.
inline Vector6d read_wrench_limit(Config& c) {
  const Vector6d limit = fully_actuated_wrench_limit();
  const auto three = [&c](const std::string& key, const std::vector<double>& v) {
    if (v.size() != 3) {
      throw ConfigError(c.source() + ": " + key + " has " + std::to_string(v.size()) +
                        " numbers (it should be [x, y, z], in F_B)");
    }
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  const std::vector<double> force =
      c.get_numbers("controller.max_force", {limit[0], limit[1], limit[2]}, positive());
  const std::vector<double> torque =
      c.get_numbers("controller.max_torque", {limit[3], limit[4], limit[5]}, positive());
  Vector6d bound;
  bound << three("controller.max_force", force), three("controller.max_torque", torque);
  return bound;
}

/// The safety settings every task reads (tasks/safety.hpp): the wrench bounds
/// (read_wrench_limit), task.envelope_distance (default F_max / K_v of `impedance`, the task's,
/// with those bounds), task.envelope_min_height and task.rod_graze_time; the envelope's weight
/// is the task's own key (weights.door.Q_envelope, weights.valve.Q_envelope).
template <class WorldParams>
void read_safety(Config& c, const WorldParams& w, ImpedanceParams impedance,
                 TaskSafetySettings& t) {
  t.wrench_limit = read_wrench_limit(c);
  impedance.wrench_limit = t.wrench_limit;
  t.envelope_distance = c.get<double>("task.envelope_distance",
                                      reference_envelope_distance(impedance, w.body), positive());
  t.envelope_min_height = c.get<double>(
      "task.envelope_min_height",
      reference_envelope_min_height(w.physics.floor_height, w.geometry.body_height));
  t.contact.rod_graze_time =
      c.get<double>("task.rod_graze_time", t.contact.rod_graze_time, non_negative());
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

/// The free-flight weights (Table II's free-flight column; FreeFlightWeights' defaults):
/// weights.free_flight.Q_pos, .Q_att, .terminal and .Q_f.
inline FreeFlightWeights read_free_flight_weights(Config& c) {
  FreeFlightWeights w;
  w.q_pos = c.get<double>("weights.free_flight.Q_pos", w.q_pos, non_negative());
  w.q_att = c.get<double>("weights.free_flight.Q_att", w.q_att, non_negative());
  w.terminal = c.get<double>("weights.free_flight.terminal", w.terminal, non_negative());
  w.q_f = c.get<double>("weights.free_flight.Q_f", w.q_f, non_negative());
  return w;
}

/// Runs `task` (run_task); writes options.output (per controller period, every
/// `log_every`-th), its _plans.csv and _meta.json (`meta`, the task's geometry, with the clock,
/// the latency model, the solver seed, amppi's version and commit, and the resolved
/// configuration `config_json`, every key with the value the run used); prints
/// progress; returns the record. SIGINT or SIGTERM ends the run at the next controller period:
/// the files are written as for a whole run, the meta file's "interrupted" names the signal
/// and the time, and Interrupted is thrown (guarded_main's exit status 130 or 143).
template <class Object, class Cost>
RunRecord run_experiment(InteractionTask<Object, Cost>& task, const nlohmann::json& meta_geometry,
                         const Options& options, const SolverConfig& solver,
                         const runtime::RuntimeConfig& runtime_config, int log_every = 1,
                         const nlohmann::json& config_json = {}) {
  check_run_work(solver, runtime_config, task.world.physics.physics_substeps);
  CheckedFile csv_file(options.output);
  auto& csv = csv_file.stream();
  csv << "time,mode,x,y,z,roll,pitch,yaw,ref_x,ref_y,ref_z,ref_roll,ref_pitch,ref_yaw,"
         "ee_x,ee_y,ee_z,object_angle,object_reference,hook_force,hook_contact,"
         "unwanted_contact,disturbed,wrench_fx,wrench_fy,wrench_fz,hook_fx,hook_fy,hook_fz,"
         "disturbance_fx,disturbance_fy,disturbance_fz,platform_contact,rod_contact,"
         "floor_contact,saturated";
  for (const auto& name : Cost::names) csv << ",cost_" << name;
  csv << "\n";
  csv_file.flush_and_check();
  CheckedFile plans_file(detail::sibling(options.output, "_plans.csv"));
  auto& plans_csv = plans_file.stream();
  plans_csv << "sequence,start_time,ready_time,release_time,optimization_seconds,cost,outcome\n";
  plans_file.flush_and_check();

  long tick = 0;
  std::size_t plans = 0;
  double next_progress = 0.0;
  const Vector6d zero_input = Vector6d::Zero();
  const auto wall_start = std::chrono::steady_clock::now();
  const double duration = runtime_config.duration;
  const ImpedanceController controller(task.world.body, task.world.impedance);
  int saturated_periods = 0;
  TaskObserver<Cost> observer;
  observer.on_tick = [&](const runtime::TickRecord<InteractionState>& r, double o_star,
                         const Cost& current_cost) {
    const bool saturated = controller.saturated(r.wrench);
    if (saturated) ++saturated_periods;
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
          << disturbance.y() << ',' << disturbance.z() << ',' << r.estimate.platform_contact
          << ',' << r.estimate.rod_contact << ',' << r.estimate.floor_contact << ','
          << saturated;
      for (double v : terms) csv << ',' << v;
      csv << '\n';
      csv_file.check();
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
                  r.estimate.hook_contact ? "in contact" : "free      ", plans, wall, left);
      std::fflush(stdout);
      next_progress += 2.0;
    }
  };
  observer.on_plan = [&](const runtime::PlanRecord& p) {
    ++plans;
    plans_csv << p.sequence << ',' << p.start_time << ',' << p.ready_time << ','
              << p.release_time << ',' << p.optimization_seconds << ',' << p.cost << ','
              << detail::outcome_name(p.outcome) << '\n';
    plans_file.check();
  };

  const StopSignals stop;
  runtime::RuntimeConfig config = runtime_config;
  config.stop_requested = [] { return StopSignals::requested(); };
  RunRecord record = run_task(task, solver, config, options.realtime, observer);
  csv_file.finish();
  plans_file.finish();
  nlohmann::json meta = meta_geometry;
  meta["clock"] = options.realtime ? "real-time" : "simulated";
  meta["latency_model"] =
      runtime_config.latency == runtime::Latency::fixed ? "fixed" : "measured";
  meta["solver_seed"] = solver.seed;
  meta["amppi_version"] = AMPPI_VERSION;
  meta["commit"] = AMPPI_BUILD_COMMIT;  // git describe --dirty at build time
  meta["config"] = config_json;
  const runtime::RunSummary& summary = record.summary;
  meta["run"] = {{"plans", summary.plans},
                 {"released", summary.released},
                 {"superseded", summary.superseded},
                 {"late", summary.late},
                 {"rejected", summary.rejected}};
  const double controller_period = 1.0 / runtime_config.rates.controller;
  meta["run"]["saturated_seconds"] = saturated_periods * controller_period;
  meta["run"]["friction_updates"] = nlohmann::json::array();
  for (const auto& [t, f] : record.friction_updates) {
    meta["run"]["friction_updates"].push_back({{"time", t}, {"friction", f}});
  }
  if (summary.stopped) {
    meta["interrupted"] = {{"signal", StopSignals::name()}, {"time", summary.end_time}};
  }
  if (options.realtime) {
    meta["run"]["control_periods"] = summary.control_periods;
    meta["run"]["control_overruns"] = summary.control_overruns;
    meta["run"]["control_skipped"] = summary.control_skipped;
    meta["run"]["scheduling"] = summary.scheduling;
  }
  CheckedFile meta_file(detail::sibling(options.output, "_meta.json"));
  meta_file.stream() << meta.dump(2) << "\n";
  meta_file.finish();
  std::printf("%s: %.1f s %s, %d plans (%d released, %d superseded, %d late, %d rejected), "
              "log %s\n",
              task.name.c_str(), record.summary.end_time,
              options.realtime ? "in real time" : "simulated", record.summary.plans,
              record.summary.released, record.summary.superseded, record.summary.late,
              record.summary.rejected, options.output.c_str());
  std::printf("  wrench at the platform's bound (controller.max_force, max_torque) for %.2f s "
              "(%d controller periods)\n",
              saturated_periods * controller_period, saturated_periods);
  if (!record.friction_updates.empty()) {  // task.learn_resistance
    std::printf("  planner's model: joint friction raised %zu times, to %.3f N m (first at "
                "t = %.2f s)\n",
                record.friction_updates.size(), record.friction_updates.back().second,
                record.friction_updates.front().first);
  }
  if (options.realtime) {
    const int periods = std::max(1, summary.control_periods);
    std::printf("  real time: %s; %d controller periods, %d overran (%.1f %%), %d skipped\n",
                summary.scheduling.c_str(), summary.control_periods, summary.control_overruns,
                100.0 * summary.control_overruns / periods, summary.control_skipped);
  }
  if (summary.stopped) {
    char when[64];
    std::snprintf(when, sizeof when, "%.2f", summary.end_time);
    const std::string what = "interrupted by " + StopSignals::name() + " at t = " + when +
                             " s: the log, the plans and the meta file hold the run so far "
                             "(\"interrupted\" in " +
                             detail::sibling(options.output, "_meta.json") +
                             "); the criteria were not judged";
    throw Interrupted(StopSignals::signal(), what);
  }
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
