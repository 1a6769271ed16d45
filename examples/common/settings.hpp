// Reading the solver's and the runtime's settings from a scenario Config, with the paper's
// values (shared/reference.md, Tables I-II and the authors' solver settings) as defaults.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "amppi/core/config.hpp"
#include "amppi/runtime/runtime.hpp"
#include "config.hpp"

namespace amppi::examples {

/// Upper bounds of the solver's sizes, far above any sane setting (the paper runs 20 rollouts of
/// 66 steps, 10 iterations): beyond them a typo would allocate gigabytes or spawn a thread per
/// rollout before the first plan.
struct SolverLimits {
  static constexpr int rollouts = 1'000'000;   ///< solver.rollouts
  static constexpr int steps = 100'000;        ///< solver.steps
  static constexpr int iterations = 10'000;    ///< solver.iterations
  static constexpr int threads = 1024;         ///< solver.threads
  /// solver.rollouts x solver.steps: the input samples alone are 48 bytes each (6 doubles).
  static constexpr double rollout_steps = 1e7;
};

/// Upper bounds of the run's rates and of its simulation work, far above any sane setting (the
/// paper: a 1 kHz plant, one Bullet step per controller period, 52800 Bullet steps per plan).
/// Beyond them a run makes no visible progress for hours (a plant at 1e9 Hz, 1e9 substeps): a
/// typo, refused before the run instead of a process that looks hung.
struct RunLimits {
  /// rates.plant [Hz]: a Bullet step of 10 us; its contact solver is not meant for less.
  static constexpr double plant_rate = 1e5;
  /// physics.substeps, Bullet steps per controller period.
  static constexpr int physics_substeps = 1000;
  /// The plant's ticks over the whole run (task.duration x rates.plant): 1e9 is the longest
  /// run (max_run_duration) at the paper's 1 kHz, hours of computing at a microsecond a step.
  static constexpr double plant_ticks = 1e9;
  /// Bullet steps one plan simulates: rollouts x iterations x steps x the controller periods
  /// in a planner step x physics.substeps. At a microsecond or more each, 1e7 is seconds per
  /// plan, where a plan is due every 0.1 s.
  static constexpr double steps_per_plan = 1e7;
};

/// Throws ConfigError when the run's work exceeds RunLimits: the plant's ticks over the run, or
/// the Bullet steps of one plan (`physics_substeps` per controller period in the rollouts).
inline void check_run_work(const SolverConfig& s, const runtime::RuntimeConfig& r,
                           int physics_substeps) {
  const double plant_ticks = r.duration * r.rates.plant;
  if (!(plant_ticks <= RunLimits::plant_ticks)) {
    std::ostringstream m;
    m << "task.duration x rates.plant = " << r.duration << " s x " << r.rates.plant
      << " Hz = " << plant_ticks << " plant steps (it should be at most " << RunLimits::plant_ticks
      << ": a shorter run or a slower plant)";
    throw ConfigError(m.str());
  }
  const double periods_per_step = std::ceil(s.dt * r.rates.controller - 1e-9);
  const double per_plan = static_cast<double>(s.rollouts) * s.iterations * s.steps *
                          std::max(1.0, periods_per_step) * physics_substeps;
  if (!(per_plan <= RunLimits::steps_per_plan)) {
    std::ostringstream m;
    m << "solver.rollouts x solver.iterations x solver.steps x (solver.dt x rates.controller) x "
         "physics.substeps = "
      << s.rollouts << " x " << s.iterations << " x " << s.steps << " x " << periods_per_step
      << " x " << physics_substeps << " = " << per_plan
      << " Bullet steps per plan (it should be at most " << RunLimits::steps_per_plan
      << ", seconds of computing for a plan due every release period)";
    throw ConfigError(m.str());
  }
}

/// The disturbances of a run, as every task reads them: disturbance.count forces
/// disturbance.force [N, F_W] on the hook, each disturbance.duration long, the first starting at
/// disturbance.first, the next disturbance.period after it [s]; `defaults` gives the defaults
/// (count 0: none, the door's and the valve's runs; the valve-disturbance experiment's three).
struct DisturbanceDefaults {
  int count = 0;
  double first = 8.0;
  double period = 10.0;
  double duration = 1.5;
  Eigen::Vector3d force{0.0, 0.0, 8.0};
};
inline std::vector<runtime::Disturbance> read_disturbances(Config& c,
                                                           const DisturbanceDefaults& d = {}) {
  const int count = c.get<int>("disturbance.count", d.count, between(0, 1000));
  const double first = c.get<double>("disturbance.first", d.first, non_negative());
  const double period = c.get<double>("disturbance.period", d.period, positive());
  const double duration = c.get<double>("disturbance.duration", d.duration, positive());
  const Eigen::Vector3d force = c.get_vector3("disturbance.force", d.force);
  if (!force.allFinite()) {
    throw ConfigError(c.source() + ": disturbance.force is not finite");
  }
  std::vector<runtime::Disturbance> out;
  for (int i = 0; i < count; ++i) {
    const double start = first + period * i;
    out.push_back({start, start + duration, force});
  }
  return out;
}

/// Longest run the examples accept for task.duration [s] (about 11.6 days): the runtime counts
/// plant ticks in 64 bits, and a run this long is a typo rather than an experiment.
inline constexpr double max_run_duration = 1e6;

/// The range of a run's duration: > 0 and at most max_run_duration.
inline Range run_duration() { return {0.0, max_run_duration, true}; }

/// The authors' MPPI settings: 20 rollouts x 10 iterations of 66 steps of 15 ms, range-normalised
/// weights with h = 20, rho = 1, 30 % cached, one noise-free sample, variance 0.25 (linear)
/// and 0.75 (angular), Savitzky-Golay 21 / 1; bounds per task.
inline SolverConfig read_solver(Config& c, double linear_bound, double angular_bound) {
  SolverConfig s;
  s.rollouts = c.get<int>("solver.rollouts", 20, between(1, SolverLimits::rollouts));
  s.iterations = c.get<int>("solver.iterations", 10, between(1, SolverLimits::iterations));
  s.steps = c.get<int>("solver.steps", 66, between(1, SolverLimits::steps));
  const double rollout_steps = static_cast<double>(s.rollouts) * s.steps;
  if (rollout_steps > SolverLimits::rollout_steps) {
    std::ostringstream m;
    m << c.source() << ": solver.rollouts x solver.steps = " << s.rollouts << " x " << s.steps
      << " would need " << rollout_steps * 6 * sizeof(double) / 1e9
      << " GB for the input samples alone (it should be at most " << SolverLimits::rollout_steps
      << " rollout-steps)";
    throw ConfigError(m.str());
  }
  // A planner step of more than a second is no plan for a 10 Hz release (and a dt of 1e6 s is
  // a typo whose one plan the runtime rejects).
  s.dt = c.get<double>("solver.dt", 0.015, {0.0, 1.0, true});
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s.threads = c.get<int>("solver.threads", std::min(cores, SolverLimits::threads),
                         between(1, SolverLimits::threads));
  s.seed = c.get<std::uint64_t>("solver.seed", 0);
  s.inverse_temperature = c.get<double>("solver.inverse_temperature", 20.0, positive());
  s.step_size = c.get<double>("solver.step_size", 1.0, {0.0, 1.0, true});
  s.caching_fraction = c.get<double>("solver.caching_fraction", 0.3, between(0.0, 0.99));
  s.smoothing_window = c.get<int>("solver.smoothing_window", 21, between(0, SolverLimits::steps));
  s.smoothing_order = c.get<int>("solver.smoothing_order", 1, between(0, SolverLimits::steps));
  const double lin_var = c.get<double>("solver.linear_variance", 0.25, non_negative());
  const double ang_var = c.get<double>("solver.angular_variance", 0.75, non_negative());
  s.noise_std = Eigen::VectorXd(6);
  s.noise_std << Eigen::Vector3d::Constant(std::sqrt(lin_var)), Eigen::Vector3d::Constant(std::sqrt(ang_var));
  const double lin = c.get<double>("solver.linear_bound", linear_bound, positive());
  const double ang = c.get<double>("solver.angular_bound", angular_bound, positive());
  s.input_max = Eigen::VectorXd(6);
  s.input_max << Eigen::Vector3d::Constant(lin), Eigen::Vector3d::Constant(ang);
  s.input_min = -s.input_max;
  c.validated("solver", [&] { s.validate(6); });
  return s;
}

/// Rates (r_r = 10 Hz, r_c = 250 Hz, plant 1 kHz), latency model and state-estimate noise.
/// On the wall clock (`realtime`) the latency model defaults to "measured": a fixed 50 ms
/// expectation releases plans before a busy computer has finished them (18 of 51 late on 2
/// cores), while on the simulated clock "fixed" makes a run the same on every machine.
inline runtime::RuntimeConfig read_runtime(Config& c, bool realtime = false) {
  runtime::RuntimeConfig r;
  r.rates.release = c.get<double>("rates.release", 10.0, positive());
  r.rates.controller = c.get<double>("rates.controller", 250.0, positive());
  r.rates.plant = c.get<double>("rates.plant", 1000.0, {0.0, RunLimits::plant_rate, true});
  const std::string latency = c.get_choice("latency.model", realtime ? "measured" : "fixed",
                                           {"fixed", "measured"});
  r.latency = latency == "fixed" ? runtime::Latency::fixed : runtime::Latency::measured;
  r.fixed_latency = c.get<double>("latency.fixed", 0.05, positive());
  r.latency_scale = c.get<double>("latency.scale", 1.0, positive());
  r.latency_margin = c.get<double>("latency.margin", 1.25, at_least(1.0));
  r.position_noise = c.get<double>("estimate_noise.position", 0.0, non_negative());
  r.attitude_noise = c.get<double>("estimate_noise.attitude", 0.0, non_negative());
  r.velocity_noise = c.get<double>("estimate_noise.velocity", 0.0, non_negative());
  r.noise_seed = c.get<std::uint64_t>("estimate_noise.seed", 1);
  // Not in the paper: with a noisy estimate, the estimator filters the pose and the twist
  // (RuntimeConfig::estimate_filter_time_constant, 20 ms; docs/tuning.md); 0: raw.
  const bool noisy = r.position_noise > 0.0 || r.attitude_noise > 0.0 || r.velocity_noise > 0.0;
  r.estimate_filter_time_constant =
      c.get<double>("estimate_noise.filter_time_constant", noisy ? 0.02 : 0.0, non_negative());
  // Not in the paper: the controller learns the plant's weight during the approach, by a
  // momentum observer (RuntimeConfig::weight_observer_bandwidth, 4 /s) or the integral of the
  // height error (RuntimeConfig::weight_estimation_gain, 8 N/(m s)); docs/tuning.md. "off":
  // eq. (10) as written.
  const std::string weight_estimation =
      c.get_choice("controller.weight_estimation", "observer", {"observer", "integral", "off"});
  const double observer_bandwidth =
      c.get<double>("controller.weight_observer_bandwidth", 4.0, positive());
  const double integral_gain =
      c.get<double>("controller.weight_estimation_gain", 8.0, positive());
  if (weight_estimation == "observer") r.weight_observer_bandwidth = observer_bandwidth;
  if (weight_estimation == "integral") r.weight_estimation_gain = integral_gain;
  r.weight_estimation_limit =
      c.get<double>("controller.weight_estimation_limit", 10.0, non_negative());
  // --realtime: the controller thread ahead of the planner's (RuntimeConfig::scheduling).
  const std::string scheduling = c.get_choice("realtime.scheduling", "automatic",
                                              {"automatic", "realtime", "nice", "none"});
  r.scheduling = scheduling == "automatic" ? runtime::Scheduling::automatic
                 : scheduling == "realtime" ? runtime::Scheduling::realtime
                 : scheduling == "nice"     ? runtime::Scheduling::nice
                                            : runtime::Scheduling::none;
  r.realtime_priority = c.get<int>("realtime.priority", 50, between(1, 99));
  r.planner_nice = c.get<int>("realtime.planner_nice", 10, between(0, 19));
  return r;
}

}  // namespace amppi::examples
