// Reading the solver's and the runtime's settings from a scenario Config, with the paper's
// values (shared/reference.md, Tables I-II and the authors' solver settings) as defaults.
#pragma once

#include <cmath>
#include <string>
#include <thread>

#include "amppi/core/config.hpp"
#include "amppi/runtime/runtime.hpp"
#include "config.hpp"

namespace amppi::examples {

/// The authors' MPPI settings: 20 rollouts x 10 iterations of 66 steps of 15 ms, range-normalised
/// weights with h = 20, rho = 1, 30 % cached, one noise-free sample, variance 0.25 (linear)
/// and 0.75 (angular), Savitzky-Golay 21 / 1; bounds per task.
inline SolverConfig read_solver(Config& c, double linear_bound, double angular_bound) {
  SolverConfig s;
  s.rollouts = c.get<int>("solver.rollouts", 20, at_least(1));
  s.iterations = c.get<int>("solver.iterations", 10, at_least(1));
  s.steps = c.get<int>("solver.steps", 66, at_least(1));
  s.dt = c.get<double>("solver.dt", 0.015, positive());
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  s.threads = c.get<int>("solver.threads", cores, at_least(1));
  s.seed = static_cast<std::uint64_t>(c.get<int>("solver.seed", 0, non_negative()));
  s.inverse_temperature = c.get<double>("solver.inverse_temperature", 20.0, positive());
  s.step_size = c.get<double>("solver.step_size", 1.0, positive());
  s.caching_fraction = c.get<double>("solver.caching_fraction", 0.3, between(0.0, 0.99));
  s.smoothing_window = c.get<int>("solver.smoothing_window", 21, non_negative());
  s.smoothing_order = c.get<int>("solver.smoothing_order", 1, non_negative());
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
inline runtime::RuntimeConfig read_runtime(Config& c) {
  runtime::RuntimeConfig r;
  r.rates.release = c.get<double>("rates.release", 10.0, positive());
  r.rates.controller = c.get<double>("rates.controller", 250.0, positive());
  r.rates.plant = c.get<double>("rates.plant", 1000.0, positive());
  const std::string latency = c.get<std::string>("latency.model", "fixed");
  if (latency == "fixed") r.latency = runtime::Latency::fixed;
  else if (latency == "measured") r.latency = runtime::Latency::measured;
  else throw ConfigError(c.source() + ": latency.model = \"" + latency +
                         "\" (it should be \"fixed\" or \"measured\")");
  r.fixed_latency = c.get<double>("latency.fixed", 0.05, positive());
  r.latency_scale = c.get<double>("latency.scale", 1.0, positive());
  r.latency_margin = c.get<double>("latency.margin", 1.25, at_least(1.0));
  r.position_noise = c.get<double>("estimate_noise.position", 0.0, non_negative());
  r.attitude_noise = c.get<double>("estimate_noise.attitude", 0.0, non_negative());
  r.velocity_noise = c.get<double>("estimate_noise.velocity", 0.0, non_negative());
  r.noise_seed = static_cast<std::uint64_t>(c.get<int>("estimate_noise.seed", 1, non_negative()));
  // Not in the paper: with a noisy estimate, the estimator filters position and velocity
  // (RuntimeConfig::estimate_filter_time_constant, 20 ms; docs/tuning.md); 0: raw.
  const bool noisy = r.position_noise > 0.0 || r.velocity_noise > 0.0;
  r.estimate_filter_time_constant =
      c.get<double>("estimate_noise.filter_time_constant", noisy ? 0.02 : 0.0, non_negative());
  // Not in the paper: the controller learns the plant's weight during the approach
  // (RuntimeConfig::weight_estimation_gain; docs/tuning.md). 0: eq. (10) as written.
  r.weight_estimation_gain = c.get<double>("controller.weight_estimation_gain", 8.0, non_negative());
  r.weight_estimation_limit =
      c.get<double>("controller.weight_estimation_limit", 10.0, non_negative());
  return r;
}

}  // namespace amppi::examples
