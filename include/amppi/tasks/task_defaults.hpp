// The solver and runtime settings the interaction tasks run with in the examples and the
// scenario sweep: the paper's (Table II, §V) where it gives them, and the departures that
// docs/tuning.md measures (the weight estimate, in the runtime).
#pragma once

#include <cmath>

#include "amppi/control/types.hpp"
#include "amppi/core/config.hpp"
#include "amppi/runtime/runtime.hpp"

namespace amppi {

/// The paper's MPPI settings for the door and valve tasks, as the examples use them: K = 20
/// rollouts, 10 iterations, N = 66 steps of 15 ms (T = 0.99 s), range-normalised weights with
/// h = 20, 30 % of the best rollouts kept, Savitzky-Golay smoothing (21 steps, order 1), noise
/// variances 0.25 (linear) and 0.75 (angular) on the reference accelerations, bounded by
/// `linear_bound` [m/s^2] and `angular_bound` [rad/s^2] (door 2 and 3, valve 4 and 1); one
/// thread (set `threads` for more: the result is the same for any count).
inline SolverConfig task_solver_config(double linear_bound, double angular_bound) {
  SolverConfig s;
  s.rollouts = 20;
  s.iterations = 10;
  s.steps = 66;
  s.dt = 0.015;
  s.threads = 1;
  s.inverse_temperature = 20.0;
  s.step_size = 1.0;
  s.caching_fraction = 0.3;
  s.smoothing_window = 21;
  s.smoothing_order = 1;
  const double linear_std = std::sqrt(0.25), angular_std = std::sqrt(0.75);
  s.noise_std = (Vector6d() << linear_std, linear_std, linear_std, angular_std, angular_std,
                 angular_std)
                    .finished();
  s.input_max = (Vector6d() << linear_bound, linear_bound, linear_bound, angular_bound,
                 angular_bound, angular_bound)
                    .finished();
  s.input_min = -s.input_max;
  return s;
}

/// The runtime settings of the examples on the simulated clock: the paper's rates (r_r =
/// 10 Hz, r_c = 250 Hz; the plant at 1 kHz), a fixed 50 ms latency, and the weight estimate
/// of the approach (the momentum observer at 4 /s, at most 10 N; RuntimeConfig::
/// weight_observer_bandwidth). Set `duration`, and `latency` = Latency::measured on the wall
/// clock.
inline runtime::RuntimeConfig task_runtime_config() {
  runtime::RuntimeConfig r;
  r.rates.release = 10.0;
  r.rates.controller = 250.0;
  r.rates.plant = 1000.0;
  r.latency = runtime::Latency::fixed;
  r.fixed_latency = 0.05;
  r.latency_scale = 1.0;
  r.latency_margin = 1.25;
  r.weight_observer_bandwidth = 4.0;
  r.weight_estimation_limit = 10.0;
  return r;
}

}  // namespace amppi
