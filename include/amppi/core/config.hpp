// SolverConfig: every setting of the MPPI solver, its default, and validate(), which rejects a
// bad value with std::invalid_argument naming the field and the value.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace amppi {

/// How rollout costs J_k become weights w_k (normalised to sum to one).
enum class Weighting {
  /// w_k = exp(-(J_k - J_min) / lambda), lambda = SolverConfig::lambda.
  fixed_lambda,
  /// w_k = exp(-h (J_k - J_min) / (J_max - J_min)), h = SolverConfig::inverse_temperature:
  /// what the paper's authors run (h = 20). Invariant to the scale of the cost.
  range_normalized,
  /// lambda chosen at every iteration so that the effective sample size
  /// (sum w)^2 / sum w^2 equals target_ess_fraction times the number of finite rollouts.
  adaptive,
};

/// Settings of amppi::Solver. Defaults are a sane start for a small problem; the paper's values
/// are in docs/tuning.md.
struct SolverConfig {
  int rollouts = 100;     ///< K: sampled input sequences per iteration.
  int steps = 50;         ///< N: steps of the horizon.
  double dt = 0.01;       ///< Step length [s]; the horizon is T = N dt.
  int iterations = 1;     ///< Iterations per update (the paper runs 10).
  int threads = 1;        ///< Workers, the calling thread included.
  std::uint64_t seed = 0; ///< Seed of the counter-based random streams.

  /// Standard deviation of the Gaussian input noise, one entry per input (diagonal Sigma).
  /// Zero disables noise on that input.
  Eigen::VectorXd noise_std;
  /// Lower and upper input bounds; empty means unbounded. Sampled inputs are clamped and the
  /// noise is recomputed from the clamped input.
  Eigen::VectorXd input_min;
  Eigen::VectorXd input_max;  ///< Upper input bounds, as input_min.
  /// Input that fills the tail of the mean after a warm-start shift (and the initial mean);
  /// empty means zero.
  Eigen::VectorXd default_input;

  /// How costs become weights; the paper's authors use range_normalized.
  Weighting weighting = Weighting::range_normalized;
  double lambda = 1.0;                ///< For Weighting::fixed_lambda (> 0).
  /// h, for Weighting::range_normalized (> 0). 20, the paper's authors' value: on gym's
  /// pendulum swing-up (benchmarks/core/pendulum_quality.cpp, 10 seeds) the median closed loop
  /// is upright at step 68 with total cost 368, against 103.5 and 507 at the former default of
  /// 10 (fixed lambda = 1: 70 and 364); on the README's quick start, total cost 90.6 against 104.3.
  double inverse_temperature = 20.0;
  double target_ess_fraction = 0.1;   ///< For Weighting::adaptive, in (0, 1].
  double ess_tolerance = 0.01;        ///< Adaptive: |ESS/K_finite - target| accepted, in (0, 1).

  /// rho of eq. (7): mean += rho sum_k w_k eps_k, in (0, 1]: 1 moves the mean to the weighted
  /// average of the samples, less damps the update; more would extrapolate past every sample.
  double step_size = 1.0;
  double caching_fraction = 0.0;  ///< Best fraction of the last iteration kept, in [0, 1).
  /// The classic MPPI control-cost term (Williams et al.; what pytorch_mppi adds): each
  /// rollout's cost gets control_cost_lambda sum_i mean_i^T Sigma^-1 (u_i - mean_i) over the
  /// free steps before the weighting, the mean being the one the samples were drawn around
  /// (inputs without noise left out). It pulls the weighting towards samples that reduce the
  /// input; with Weighting::fixed_lambda, set it to lambda for the information-theoretic
  /// weights. 0: off (>= 0; the paper's authors' solver has no such term).
  double control_cost_lambda = 0.0;
  /// One rollout of the mean itself in every iteration; needs rollouts >= 2, or nothing would be
  /// sampled.
  bool noise_free_sample = true;

  /// Savitzky-Golay window: 0 disables smoothing; else odd, at least 3 (a window of one point
  /// would not smooth), greater than smoothing_order and at most steps.
  int smoothing_window = 0;
  int smoothing_order = 1;   ///< Savitzky-Golay polynomial order (>= 0).

  bool record_rollouts = false;  ///< Keep the states of the last iteration's rollouts (plots).
  /// Roll out through the model's lane-parallel M::Batch when it has one (BatchModel): the same
  /// rollouts, several per SIMD instruction. false: always one scalar model per rollout.
  bool use_batch_model = true;

  /// Throws std::invalid_argument naming the first bad field. `input_size` is the model's
  /// input dimension, against which the vectors are checked.
  void validate(Eigen::Index input_size) const {
    require(rollouts >= 1, "rollouts", rollouts, "at least 1");
    require(!noise_free_sample || rollouts >= 2, "rollouts", rollouts,
            "at least 2 with noise_free_sample: rollout 0 is the mean itself, so one rollout "
            "would never sample");
    require(steps >= 1, "steps", steps, "at least 1");
    // A subnormal dt (1e-320) has lost its precision, and 1 / dt overflows.
    require(std::isnormal(dt) && dt > 0.0, "dt", dt, "finite, > 0 and a normal number");
    require(std::isfinite(dt * steps), "steps x dt", dt * steps, "finite");
    require(iterations >= 1, "iterations", iterations, "at least 1");
    require(threads >= 1, "threads", threads, "at least 1");
    check_vector(noise_std, "noise_std", input_size, false);
    for (Eigen::Index i = 0; i < noise_std.size(); ++i) {
      require(noise_std[i] >= 0.0, "noise_std[" + std::to_string(i) + "]", noise_std[i], ">= 0");
    }
    check_vector(input_min, "input_min", input_size, true, true);
    check_vector(input_max, "input_max", input_size, true, true);
    if (input_min.size() != input_max.size()) {
      fail("input_min/input_max", std::to_string(input_min.size()) + "/" +
                                      std::to_string(input_max.size()) + " entries",
           "both empty or both of the input size");
    }
    const double inf = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < input_min.size(); ++i) {
      // Infinite bounds mean unbounded on that side: -inf below, +inf above, never the reverse
      // (input_min = input_max = +inf would make every input +inf).
      if (input_min[i] == inf) fail(indexed("input_min", i), to_string(input_min[i]), "finite or -inf");
      if (input_max[i] == -inf) fail(indexed("input_max", i), to_string(input_max[i]), "finite or +inf");
      if (input_min[i] > input_max[i]) {
        fail(indexed("input_min", i), to_string(input_min[i]),
             "<= " + indexed("input_max", i) + " = " + to_string(input_max[i]));
      }
    }
    check_vector(default_input, "default_input", input_size, true);
    switch (weighting) {
      case Weighting::fixed_lambda:
      case Weighting::range_normalized:
      case Weighting::adaptive:
        break;
      default:
        fail("weighting", std::to_string(static_cast<int>(weighting)),
             "fixed_lambda, range_normalized or adaptive");
    }
    require(std::isfinite(lambda) && lambda > 0.0, "lambda", lambda, "finite and > 0");
    require(std::isfinite(inverse_temperature) && inverse_temperature > 0.0,
            "inverse_temperature", inverse_temperature, "finite and > 0");
    require(target_ess_fraction > 0.0 && target_ess_fraction <= 1.0, "target_ess_fraction",
            target_ess_fraction, "in (0, 1]");
    require(ess_tolerance > 0.0 && ess_tolerance < 1.0, "ess_tolerance", ess_tolerance,
            "in (0, 1)");
    require(step_size > 0.0 && step_size <= 1.0, "step_size", step_size, "in (0, 1]");
    require(caching_fraction >= 0.0 && caching_fraction < 1.0, "caching_fraction",
            caching_fraction, "in [0, 1)");
    require(std::isfinite(control_cost_lambda) && control_cost_lambda >= 0.0,
            "control_cost_lambda", control_cost_lambda, "finite and >= 0");
    require(smoothing_order >= 0, "smoothing_order", smoothing_order, ">= 0");
    if (smoothing_window != 0) {
      require(smoothing_window >= 3 && smoothing_window % 2 == 1, "smoothing_window",
              smoothing_window, "0 (off) or odd and at least 3");
      require(smoothing_window > smoothing_order, "smoothing_window", smoothing_window,
              "greater than smoothing_order = " + std::to_string(smoothing_order));
      require(smoothing_window <= steps, "smoothing_window", smoothing_window,
              "at most steps = " + std::to_string(steps));
    }
  }

 private:
  static std::string indexed(const char* field, Eigen::Index i) {
    std::ostringstream s;
    s << field << '[' << i << ']';
    return s.str();
  }
  static std::string to_string(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  [[noreturn]] static void fail(const std::string& field, const std::string& value,
                                const std::string& expected) {
    throw std::invalid_argument("amppi::SolverConfig: " + field + " = " + value +
                                " (it should be " + expected + ")");
  }
  static void require(bool ok, const std::string& field, double value,
                      const std::string& expected) {
    if (!ok) fail(field, to_string(value), expected);
  }
  static void check_vector(const Eigen::VectorXd& v, const std::string& field, Eigen::Index n,
                           bool may_be_empty, bool allow_infinite = false) {
    if (v.size() == 0 && may_be_empty) return;
    if (v.size() != n) {
      fail(field, std::to_string(v.size()) + " entries",
           std::to_string(n) + " entries, one per input" + (may_be_empty ? ", or empty" : ""));
    }
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      const bool ok = std::isfinite(v[i]) || (allow_infinite && std::isinf(v[i]));
      if (!ok) {
        fail(field + "[" + std::to_string(i) + "]", to_string(v[i]),
             allow_infinite ? "a number (infinite means unbounded)" : "finite");
      }
    }
  }
};

}  // namespace amppi
