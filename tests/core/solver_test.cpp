// Tests of amppi::Solver: convergence on problems with a known answer, determinism, the hold
// window, bounds, caching, weights, adaptive temperature, warm start and failure handling.
#include "amppi/core/solver.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <limits>
#include <mutex>
#include <numbers>
#include <numeric>
#include <thread>
#include <vector>

#include "toy_models.hpp"

namespace amppi {
namespace {

using testing::DoubleIntegrator;
using testing::GoalCost;
using testing::Pendulum;
using testing::SwingUpCost;
using testing::wrap_angle;
using Input1 = Eigen::Matrix<double, 1, 1>;

SolverConfig pendulum_config() {
  SolverConfig cfg;
  cfg.rollouts = 1000;
  cfg.steps = 15;
  cfg.dt = 0.05;
  cfg.noise_std = Eigen::VectorXd::Constant(1, 1.0);
  cfg.input_min = Eigen::VectorXd::Constant(1, -2.0);
  cfg.input_max = Eigen::VectorXd::Constant(1, 2.0);
  cfg.weighting = Weighting::fixed_lambda;
  cfg.lambda = 1.0;
  return cfg;
}

template <class S>
bool bitwise_equal(const std::vector<S>& a, const std::vector<S>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(S)) == 0;
}

TEST(Solver, DrivesDoubleIntegratorToGoal) {
  // Closed loop from rest at 0 to rest at 1 in 5 s; three seeds, so a lucky one cannot pass it.
  for (std::uint64_t seed : {0u, 1u, 2u}) {
    SolverConfig cfg;
    cfg.rollouts = 256;
    cfg.steps = 30;
    cfg.dt = 0.05;
    cfg.iterations = 3;
    cfg.seed = seed;
    cfg.noise_std = Eigen::VectorXd::Constant(1, 1.0);
    cfg.input_min = Eigen::VectorXd::Constant(1, -4.0);
    cfg.input_max = Eigen::VectorXd::Constant(1, 4.0);
    cfg.weighting = Weighting::adaptive;
    Solver<DoubleIntegrator, GoalCost> solver(DoubleIntegrator{}, GoalCost{1.0}, cfg);
    DoubleIntegrator plant;
    double t = 0.0;
    for (int i = 0; i < 100; ++i) {
      solver.update(plant.state(), t);
      plant.step(solver.inputs().front(), cfg.dt);
      t += cfg.dt;
    }
    EXPECT_NEAR(plant.state()[0], 1.0, 0.02) << "seed " << seed;
    EXPECT_NEAR(plant.state()[1], 0.0, 0.05) << "seed " << seed;
  }
}

TEST(Solver, SwingsUpAndHoldsPendulum) {
  const SolverConfig cfg = pendulum_config();
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  Pendulum plant;
  plant.reset(Eigen::Vector2d(std::numbers::pi, 0.0));  // hanging still
  int upright_since = -1;
  double t = 0.0;
  for (int step = 0; step < 200; ++step) {
    solver.update(plant.state(), t);
    plant.step(solver.inputs().front(), cfg.dt);
    t += cfg.dt;
    const bool upright = std::abs(wrap_angle(plant.state()[0])) < 0.1;
    if (!upright) upright_since = -1;
    else if (upright_since < 0) upright_since = step;
  }
  ASSERT_GE(upright_since, 0) << "not upright at the end";
  EXPECT_LT(upright_since, 150) << "upright only from step " << upright_since;
}

std::vector<Input1> pendulum_inputs(int threads, std::uint64_t seed, int rollouts = 300) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = rollouts;
  cfg.iterations = 3;
  cfg.threads = threads;
  cfg.seed = seed;
  cfg.caching_fraction = 0.3;
  cfg.weighting = Weighting::adaptive;
  cfg.smoothing_window = 5;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  Pendulum plant;
  plant.reset(Eigen::Vector2d(3.0, 0.0));
  std::vector<Input1> all;
  for (int step = 0; step < 5; ++step) {
    solver.update(plant.state(), 0.05 * step, 0.05 * step + 0.1);
    all.insert(all.end(), solver.inputs().begin(), solver.inputs().end());
    plant.step(solver.inputs().front(), cfg.dt);
  }
  return all;
}

TEST(Solver, IsBitIdenticalForAnyThreadCount) {
  const auto one = pendulum_inputs(1, 7);
  EXPECT_TRUE(bitwise_equal(one, pendulum_inputs(2, 7)));
  EXPECT_TRUE(bitwise_equal(one, pendulum_inputs(7, 7)));
}

// From K = 512 the weights and the weighted sums run block-wise on every thread, each worker's
// share of the blocks split in parts that a free worker may take: thread counts that split the
// blocks unevenly (3, 7), and more threads than a worker's share has parts.
TEST(Solver, IsBitIdenticalForAnyThreadCountWithParallelBlockPasses) {
  const auto one = pendulum_inputs(1, 7, 1000);
  for (int threads : {2, 3, 7, 40}) {
    EXPECT_TRUE(bitwise_equal(one, pendulum_inputs(threads, 7, 1000))) << threads << " threads";
  }
}

TEST(Solver, DifferentSeedGivesDifferentSamples) {
  EXPECT_FALSE(bitwise_equal(pendulum_inputs(1, 7), pendulum_inputs(1, 8)));
}

TEST(Solver, HoldWindowIsUntouchedByAnUpdate) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 200;
  cfg.smoothing_window = 5;
  cfg.record_rollouts = true;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  const Eigen::Vector2d x0(3.0, 0.0);
  solver.update(x0, 0.0);
  const std::vector<Input1> before = solver.inputs();
  // Next update two steps later, holding until 0.1 + 0.1: steps 0..1 of the new grid held.
  solver.update(x0, 0.1, 0.2);
  ASSERT_EQ(solver.hold_steps(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(solver.inputs()[i][0], before[i + 2][0]) << "held step " << i << " changed";
    for (std::size_t k = 0; k < 200; ++k) {
      EXPECT_EQ(solver.sample_inputs(k)[i][0], before[i + 2][0]) << "noise in held step";
    }
  }
  EXPECT_NE(solver.inputs()[2][0], before[4][0]) << "the free part should move";
}

TEST(Solver, HoldWindowRoundsPartialStepsUp) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 10;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(1.0, 0.0), 0.0, 0.07);  // 1.4 steps: the second step is held too
  EXPECT_EQ(solver.hold_steps(), 2u);
  solver.update(Eigen::Vector2d(1.0, 0.0), 0.05, 0.0);  // in the past: nothing held
  EXPECT_EQ(solver.hold_steps(), 0u);
  solver.update(Eigen::Vector2d(1.0, 0.0), 0.1, 100.0);  // beyond the horizon: all held
  EXPECT_EQ(solver.hold_steps(), 15u);
}

TEST(Solver, SamplesRespectInputBounds) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 500;
  cfg.noise_std = Eigen::VectorXd::Constant(1, 10.0);  // most samples hit a bound
  cfg.input_min = Eigen::VectorXd::Constant(1, -0.5);
  cfg.input_max = Eigen::VectorXd::Constant(1, 1.5);
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  for (std::size_t k = 0; k < 500; ++k) {
    for (const auto& u : solver.sample_inputs(k)) {
      ASSERT_GE(u[0], -0.5);
      ASSERT_LE(u[0], 1.5);
    }
  }
  for (const auto& u : solver.inputs()) {
    EXPECT_GE(u[0], -0.5);
    EXPECT_LE(u[0], 1.5);
  }
}

TEST(Solver, WeightsSumToOneAndFavourLowCost) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 300;
  for (Weighting w : {Weighting::fixed_lambda, Weighting::range_normalized, Weighting::adaptive}) {
    cfg.weighting = w;
    Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
    solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
    const auto weights = solver.weights();
    const auto costs = solver.costs();
    EXPECT_NEAR(std::accumulate(weights.begin(), weights.end(), 0.0), 1.0, 1e-12);
    const auto best = std::min_element(costs.begin(), costs.end()) - costs.begin();
    const auto heaviest = std::max_element(weights.begin(), weights.end()) - weights.begin();
    EXPECT_EQ(best, heaviest);
  }
}

TEST(Solver, RangeNormalisedWeightsFollowTheAuthorsFormula) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 50;
  cfg.weighting = Weighting::range_normalized;
  cfg.inverse_temperature = 20.0;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  const auto c = solver.costs();
  const double lo = *std::min_element(c.begin(), c.end());
  const double hi = *std::max_element(c.begin(), c.end());
  double total = 0.0;
  for (double j : c) total += std::exp(-20.0 * (j - lo) / (hi - lo));
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_NEAR(solver.weights()[k], std::exp(-20.0 * (c[k] - lo) / (hi - lo)) / total, 1e-14);
  }
}

TEST(Solver, AdaptiveTemperatureReachesEffectiveSampleSizeTarget) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 400;
  cfg.iterations = 3;
  cfg.weighting = Weighting::adaptive;
  for (double target : {0.05, 0.2, 0.5}) {
    cfg.target_ess_fraction = target;
    Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
    solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
    for (const auto& s : solver.stats()) {
      // Tolerance: ess_tolerance (1 % of K) around the target.
      EXPECT_NEAR(s.effective_sample_size / s.finite_rollouts, target, cfg.ess_tolerance)
          << "target " << target;
    }
  }
}

TEST(Solver, NoiseFreeSampleIsTheMean) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 50;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  const std::vector<Input1> mean_before = solver.inputs();
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);  // same time: no shift
  const auto first = solver.sample_inputs(0);
  for (std::size_t i = 0; i < mean_before.size(); ++i) EXPECT_EQ(first[i][0], mean_before[i][0]);
}

TEST(Solver, CacheKeepsTheBestRollouts) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 100;
  cfg.iterations = 2;
  cfg.caching_fraction = 0.3;
  cfg.record_rollouts = true;  // every slot simulated: costs can be compared
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  ASSERT_EQ(solver.cache_size(), 30u);
  // One iteration first, to know what the best 30 of it are.
  SolverConfig one = cfg;
  one.iterations = 1;
  Solver<Pendulum, SwingUpCost> first(Pendulum{}, SwingUpCost{}, one);
  first.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  std::vector<double> best(first.costs().begin(), first.costs().end());
  std::sort(best.begin(), best.end());
  best.resize(30);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  // Slots 1..30 of the second iteration hold the best 30 of the first, in order of cost.
  for (std::size_t c = 0; c < 30; ++c) EXPECT_EQ(solver.costs()[1 + c], best[c]) << c;
  EXPECT_EQ(solver.stats()[1].simulated_rollouts, 100);
}

TEST(Solver, CachedRolloutsAreNotSimulatedAgainWithinAnUpdate) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 100;
  cfg.iterations = 3;
  cfg.caching_fraction = 0.3;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  EXPECT_EQ(solver.stats()[0].simulated_rollouts, 100);
  EXPECT_EQ(solver.stats()[1].simulated_rollouts, 70);
  EXPECT_EQ(solver.stats()[2].simulated_rollouts, 70);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.05);  // new x0 and a shift: the cache is re-run
  EXPECT_EQ(solver.stats()[0].simulated_rollouts, 100);
}

// SolverConfig::control_cost_lambda: each rollout's cost gets lambda_c sum_i mean_i^T Sigma^-1
// (u_i - mean_i), the samples themselves unchanged; the same for any thread count; a cached
// rollout gets the term around the mean of the iteration that reuses it.
TEST(Solver, ControlCostTermIsAddedAroundTheMeanTheSamplesCameFrom) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 600;  // parallel block phases from 512
  cfg.noise_std = Eigen::VectorXd::Constant(1, 0.8);
  cfg.default_input = Eigen::VectorXd::Constant(1, 0.5);  // the first mean: 0.5 everywhere
  SolverConfig with = cfg;
  with.control_cost_lambda = 2.0;
  Solver<Pendulum, SwingUpCost> plain(Pendulum{}, SwingUpCost{}, cfg);
  Solver<Pendulum, SwingUpCost> term(Pendulum{}, SwingUpCost{}, with);
  const Eigen::Vector2d x0(2.0, 0.0);
  plain.update(x0, 0.0);
  term.update(x0, 0.0);
  for (std::size_t k = 0; k < 600; ++k) {
    ASSERT_TRUE(std::equal(plain.sample_inputs(k).begin(), plain.sample_inputs(k).end(),
                           term.sample_inputs(k).begin()));
    double expected = 0.0;
    for (const Input1& u : term.sample_inputs(k)) expected += 0.5 / (0.8 * 0.8) * (u[0] - 0.5);
    EXPECT_NEAR(term.costs()[k] - plain.costs()[k], 2.0 * expected, 1e-9 * (1.0 + plain.costs()[k]))
        << k;
  }
  EXPECT_EQ(term.costs()[0], plain.costs()[0]);  // the noise-free rollout: no noise, no term
  // Thread counts and the cache (iterations reuse cached rollouts' own costs).
  with.iterations = 3;
  with.caching_fraction = 0.2;
  std::vector<Input1> reference;
  for (int threads : {1, 2}) {
    with.threads = threads;
    Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, with);
    solver.update(x0, 0.0);
    solver.update(x0, 0.05);
    if (threads == 1) {
      reference = solver.inputs();
    } else {
      EXPECT_TRUE(bitwise_equal(solver.inputs(), reference));
    }
  }
}

TEST(Solver, WarmStartShiftsByWholeSteps) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 100;
  cfg.default_input = Eigen::VectorXd::Constant(1, 0.25);
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  const std::vector<Input1> before = solver.inputs();
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.15, 0.15 + 0.75);  // 3 steps on, 15 held: no change
  for (std::size_t i = 0; i + 3 < 15; ++i) EXPECT_EQ(solver.inputs()[i][0], before[i + 3][0]);
  for (std::size_t i = 12; i < 15; ++i) EXPECT_EQ(solver.inputs()[i][0], 0.25);
}

TEST(Solver, WarmStartHoldsInputsForFractionalShifts) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 100;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  const std::vector<Input1> before = solver.inputs();
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.06, 10.0);  // 1.2 steps on: step i takes old 1 + i
  for (std::size_t i = 0; i + 1 < 15; ++i) EXPECT_EQ(solver.inputs()[i][0], before[i + 1][0]);
}

TEST(Solver, WarmStartReplacesTheMean) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 50;
  cfg.caching_fraction = 0.2;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  std::vector<Input1> given(10, Input1(1.5));
  given[0] = Input1(7.0);  // clamped to the bound 2
  solver.warm_start(0.5, given);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.55, 10.0);  // one step on, everything held
  for (std::size_t i = 0; i < 9; ++i) EXPECT_EQ(solver.inputs()[i][0], 1.5);
  for (std::size_t i = 9; i < 15; ++i) EXPECT_EQ(solver.inputs()[i][0], 0.0);  // default
  solver.warm_start(0.6, given);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.6, 10.0);
  EXPECT_EQ(solver.inputs()[0][0], 2.0);
  EXPECT_THROW(solver.warm_start(std::nan(""), given), std::invalid_argument);
}

TEST(Solver, RejectsTimeGoingBackwards) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 10;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 1.0);
  EXPECT_THROW(solver.update(Eigen::Vector2d(2.0, 0.0), 0.5), std::invalid_argument);
  solver.reset();
  EXPECT_NO_THROW(solver.update(Eigen::Vector2d(2.0, 0.0), 0.5));
}

/// A cost that is NaN for inputs above a threshold, or always.
struct PartlyBrokenCost {
  double nan_above = 0.0;
  [[nodiscard]] double stage(const Eigen::Vector2d& x, const Input1& u, double) const {
    if (u[0] > nan_above) return std::numeric_limits<double>::quiet_NaN();
    return x.squaredNorm();
  }
  [[nodiscard]] double terminal(const Eigen::Vector2d&) const { return 0.0; }
};

TEST(Solver, NonFiniteRolloutsGetZeroWeight) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 200;
  Solver<Pendulum, PartlyBrokenCost> solver(Pendulum{}, PartlyBrokenCost{0.5}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  int finite = 0;
  for (std::size_t k = 0; k < 200; ++k) {
    if (std::isfinite(solver.costs()[k])) ++finite;
    else EXPECT_EQ(solver.weights()[k], 0.0);
  }
  EXPECT_EQ(solver.stats().back().finite_rollouts, finite);
  EXPECT_GT(finite, 0);
  for (const auto& u : solver.inputs()) EXPECT_TRUE(std::isfinite(u[0]));
}

TEST(Solver, KeepsTheMeanWhenNoRolloutIsFinite) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 50;
  cfg.default_input = Eigen::VectorXd::Constant(1, 1.0);
  Solver<Pendulum, PartlyBrokenCost> solver(Pendulum{}, PartlyBrokenCost{-10.0}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  EXPECT_FALSE(solver.stats().back().mean_updated);
  EXPECT_EQ(solver.stats().back().finite_rollouts, 0);
  for (const auto& u : solver.inputs()) EXPECT_EQ(u[0], 1.0);
  for (double w : solver.weights()) EXPECT_EQ(w, 0.0);
}

/// The double integrator driven to a goal: 200 rollouts of 20 steps of 0.05 s.
SolverConfig goal_config() {
  SolverConfig cfg;
  cfg.rollouts = 200;
  cfg.steps = 20;
  cfg.dt = 0.05;
  cfg.noise_std = Eigen::VectorXd::Constant(1, 2.0);
  return cfg;
}

TEST(Solver, SetCostChangesTheNextUpdate) {
  Solver<DoubleIntegrator, GoalCost> solver(DoubleIntegrator{}, GoalCost{1.0}, goal_config());
  solver.update(Eigen::Vector2d::Zero(), 0.0);
  EXPECT_GT(solver.inputs().front()[0], 0.0);
  solver.set_cost(GoalCost{-1.0});
  solver.reset();
  solver.update(Eigen::Vector2d::Zero(), 0.0);
  EXPECT_LT(solver.inputs().front()[0], 0.0);
  EXPECT_EQ(solver.cost().goal, -1.0);
}

/// The double integrator with an input gain: x'' = gain u.
struct GainIntegrator {
  using State = Eigen::Vector2d;
  using Input = Eigen::Matrix<double, 1, 1>;
  double gain = 1.0;
  State x = State::Zero();
  void reset(const State& s) { x = s; }
  void step(const Input& u, double dt) {
    x[0] += x[1] * dt + 0.5 * gain * u[0] * dt * dt;
    x[1] += gain * u[0] * dt;
  }
  [[nodiscard]] const State& state() const { return x; }
};

TEST(Solver, EditModelsChangesWhatTheNextUpdateSimulates) {
  SolverConfig cfg = goal_config();
  cfg.caching_fraction = 0.3;
  cfg.iterations = 2;
  std::vector<std::vector<Input1>> per_threads;
  for (int threads : {1, 2, 3}) {
    cfg.threads = threads;
    Solver<GainIntegrator, GoalCost> solver(GainIntegrator{}, GoalCost{1.0}, cfg);
    solver.update(Eigen::Vector2d::Zero(), 0.0);
    EXPECT_GT(solver.inputs().front()[0], 0.0);
    solver.edit_models([](GainIntegrator& m) { m.gain = -1.0; });  // the input now pushes back
    for (int i = 1; i <= 6; ++i) solver.update(Eigen::Vector2d::Zero(), 0.05 * i);
    // The rollout is the edited model's: v after one step is gain u dt.
    EXPECT_DOUBLE_EQ(solver.rollout()[1][1], -solver.inputs()[0][0] * cfg.dt);
    EXPECT_LT(solver.inputs().front()[0], 0.0);  // towards the goal through gain -1
    per_threads.push_back(solver.inputs());
  }
  EXPECT_TRUE(bitwise_equal(per_threads[0], per_threads[1]));  // deterministic for any count
  EXPECT_TRUE(bitwise_equal(per_threads[0], per_threads[2]));
}

TEST(Solver, RolloutIsTheOptimalSequenceFromX0) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 100;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  const Eigen::Vector2d x0(2.0, 0.5);
  solver.update(x0, 0.0);
  ASSERT_EQ(solver.rollout().size(), 16u);
  Pendulum replay;
  replay.reset(x0);
  EXPECT_EQ(solver.rollout().front(), x0);
  for (std::size_t i = 0; i < 15; ++i) {
    replay.step(solver.inputs()[i], cfg.dt);
    EXPECT_EQ(solver.rollout()[i + 1], replay.state());
  }
  EXPECT_TRUE(std::isfinite(solver.rollout_cost()));
}

TEST(Solver, RejectsNonFiniteInitialState) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 10;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  try {
    solver.update(Eigen::Vector2d(std::nan(""), 0.0), 0.0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("x0"), std::string::npos) << e.what();
  }
}

/// Each invalid field throws std::invalid_argument whose message names it and its value.
struct InvalidCase {
  const char* field;
  const char* value;
  void (*spoil)(SolverConfig&);
};

class SolverConfigValidation : public ::testing::TestWithParam<InvalidCase> {};

TEST_P(SolverConfigValidation, ThrowsNamingTheField) {
  SolverConfig cfg = pendulum_config();
  GetParam().spoil(cfg);
  try {
    Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
    FAIL() << "no throw for " << GetParam().field;
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(GetParam().field), std::string::npos) << what;
    EXPECT_NE(what.find(GetParam().value), std::string::npos) << what;
  }
}

INSTANTIATE_TEST_SUITE_P(
    EachField, SolverConfigValidation,
    ::testing::Values(
        InvalidCase{"rollouts", "0", [](SolverConfig& c) { c.rollouts = 0; }},
        InvalidCase{"control_cost_lambda", "-1", [](SolverConfig& c) { c.control_cost_lambda = -1.0; }},
        InvalidCase{"control_cost_lambda", "nan",
                    [](SolverConfig& c) { c.control_cost_lambda = std::nan(""); }},
        InvalidCase{"steps", "0", [](SolverConfig& c) { c.steps = 0; }},
        InvalidCase{"threads", "0", [](SolverConfig& c) { c.threads = 0; }},
        InvalidCase{"iterations", "-1", [](SolverConfig& c) { c.iterations = -1; }},
        InvalidCase{"dt", "0", [](SolverConfig& c) { c.dt = 0.0; }},
        InvalidCase{"dt", "-0.1", [](SolverConfig& c) { c.dt = -0.1; }},
        InvalidCase{"noise_std[0]", "-1", [](SolverConfig& c) { c.noise_std[0] = -1.0; }},
        InvalidCase{"noise_std[0]", "nan", [](SolverConfig& c) { c.noise_std[0] = std::nan(""); }},
        InvalidCase{"noise_std", "2 entries",
                    [](SolverConfig& c) { c.noise_std = Eigen::VectorXd::Ones(2); }},
        InvalidCase{"input_min[0]", "3", [](SolverConfig& c) { c.input_min[0] = 3.0; }},
        InvalidCase{"input_min/input_max", "0/1",
                    [](SolverConfig& c) { c.input_min.resize(0); }},
        InvalidCase{"default_input[0]", "inf",
                    [](SolverConfig& c) {
                      c.default_input = Eigen::VectorXd::Constant(
                          1, std::numeric_limits<double>::infinity());
                    }},
        InvalidCase{"lambda", "0", [](SolverConfig& c) { c.lambda = 0.0; }},
        InvalidCase{"inverse_temperature", "-2",
                    [](SolverConfig& c) { c.inverse_temperature = -2.0; }},
        InvalidCase{"target_ess_fraction", "1.5",
                    [](SolverConfig& c) { c.target_ess_fraction = 1.5; }},
        InvalidCase{"step_size", "0", [](SolverConfig& c) { c.step_size = 0.0; }},
        InvalidCase{"caching_fraction", "1", [](SolverConfig& c) { c.caching_fraction = 1.0; }},
        InvalidCase{"caching_fraction", "-0.1",
                    [](SolverConfig& c) { c.caching_fraction = -0.1; }},
        InvalidCase{"smoothing_window", "4", [](SolverConfig& c) { c.smoothing_window = 4; }},
        InvalidCase{"smoothing_window", "1",
                    [](SolverConfig& c) {
                      c.smoothing_window = 1;
                      c.smoothing_order = 1;
                    }},
        InvalidCase{"smoothing_window", "21", [](SolverConfig& c) { c.smoothing_window = 21; }},
        // A window of one point smooths nothing: 0 is "off".
        InvalidCase{"smoothing_window", "1",
                    [](SolverConfig& c) {
                      c.smoothing_window = 1;
                      c.smoothing_order = 0;
                    }},
        // Both bounds +inf would make every input +inf; -inf above is as wrong.
        InvalidCase{"input_min[0]", "inf",
                    [](SolverConfig& c) {
                      c.input_min[0] = c.input_max[0] = std::numeric_limits<double>::infinity();
                    }},
        InvalidCase{"input_max[0]", "-inf",
                    [](SolverConfig& c) {
                      c.input_min[0] = c.input_max[0] = -std::numeric_limits<double>::infinity();
                    }},
        InvalidCase{"dt", "e-321", [](SolverConfig& c) { c.dt = 1e-320; }},
        InvalidCase{"step_size", "1e+308", [](SolverConfig& c) { c.step_size = 1e308; }},
        InvalidCase{"step_size", "1.5", [](SolverConfig& c) { c.step_size = 1.5; }},
        InvalidCase{"weighting", "7", [](SolverConfig& c) { c.weighting = static_cast<Weighting>(7); }},
        // Rollout 0 is the noise-free mean: one rollout would never sample.
        InvalidCase{"rollouts", "noise_free_sample", [](SolverConfig& c) { c.rollouts = 1; }}));

TEST(SolverConfig, InfiniteBoundsOnTheirOwnSideMeanUnbounded) {
  SolverConfig cfg = pendulum_config();
  cfg.input_min[0] = -std::numeric_limits<double>::infinity();
  cfg.input_max[0] = std::numeric_limits<double>::infinity();
  EXPECT_NO_THROW(cfg.validate(1));
  cfg.rollouts = 1;
  cfg.noise_free_sample = false;  // one rollout that samples is fine
  EXPECT_NO_THROW(cfg.validate(1));
}

TEST(Solver, WarmStartWithANonFiniteInputChangesNothing) {
  SolverConfig cfg = pendulum_config();
  cfg.rollouts = 50;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.0);
  const std::vector<Input1> before = solver.inputs();
  const double time_before = solver.time();
  std::vector<Input1> given(10, Input1(1.5));
  given[7] = Input1(std::nan(""));
  EXPECT_THROW(solver.warm_start(0.5, given), std::invalid_argument);
  EXPECT_TRUE(bitwise_equal(solver.inputs(), before));
  EXPECT_EQ(solver.time(), time_before);
  solver.update(Eigen::Vector2d(2.0, 0.0), 0.05);
  for (const auto& u : solver.inputs()) EXPECT_TRUE(std::isfinite(u[0]));
}

/// Stage cost 0; terminal cost +-1.5e308 by the sign of the first input: finite costs whose
/// range (3e308) overflows.
struct HugeRangeCost {
  [[nodiscard]] double stage(const Eigen::Vector2d&, const Input1& u, double) const {
    return u[0] > 0.0 ? 1.0 : 0.0;
  }
  [[nodiscard]] double terminal(const Eigen::Vector2d& x) const {
    return x[1] > 0.0 ? 1.5e308 : -1.5e308;
  }
};

TEST(Solver, CostsWhoseRangeOverflowsStillGiveFiniteWeights) {
  for (Weighting weighting :
       {Weighting::fixed_lambda, Weighting::range_normalized, Weighting::adaptive}) {
    SolverConfig cfg;
    cfg.rollouts = 64;
    cfg.steps = 5;
    cfg.dt = 0.05;
    cfg.noise_std = Eigen::VectorXd::Constant(1, 1.0);
    cfg.weighting = weighting;
    Solver<DoubleIntegrator, HugeRangeCost> solver(DoubleIntegrator{}, HugeRangeCost{}, cfg);
    solver.update(Eigen::Vector2d::Zero(), 0.0);
    const IterationStats& s = solver.stats().back();
    ASSERT_TRUE(s.mean_updated);
    EXPECT_EQ(s.min_cost, -1.5e308);
    EXPECT_EQ(s.max_cost, 1.5e308);
    double total = 0.0;
    for (double w : solver.weights()) {
      EXPECT_TRUE(std::isfinite(w));
      total += w;
    }
    EXPECT_NEAR(total, 1.0, 1e-12);
    for (const auto& u : solver.inputs()) EXPECT_TRUE(std::isfinite(u[0])) << static_cast<int>(weighting);
    // The weight is on the rollouts that end moving backwards (-1.5e308).
    EXPECT_LT(solver.rollout().back()[1], 0.0) << static_cast<int>(weighting);
  }
}

/// A double integrator with a hidden memory of its inputs (like a simulator's cached contacts):
/// the state does not say what the next step does, so only a full snapshot can resume it.
struct StickyIntegrator {
  using State = Eigen::Vector2d;
  using Input = Eigen::Matrix<double, 1, 1>;
  static inline std::atomic<long> steps{0};  // over every copy
  State x = State::Zero();
  double memory = 0.0;
  void reset(const State& s) {
    x = s;
    memory = 0.0;
  }
  void step(const Input& u, double dt) {
    ++steps;
    memory = 0.5 * memory + u[0];
    x[0] += x[1] * dt;
    x[1] += memory * dt;
  }
  [[nodiscard]] const State& state() const { return x; }
};

/// The same model as a SnapshotModel; `can_save` false makes every save fail.
struct StickyWithSnapshots : StickyIntegrator {
  struct Snapshot {
    State x = State::Zero();
    double memory = 0.0;
  };
  bool can_save = true;
  bool save(Snapshot& s) const {
    s.x = x;
    s.memory = memory;
    return can_save;
  }
  void restore(const Snapshot& s) {
    x = s.x;
    memory = s.memory;
  }
};
static_assert(SnapshotModel<StickyWithSnapshots> && !SnapshotModel<StickyIntegrator>);

/// Five updates with a hold window of three steps; every output of each, and the model steps.
template <class M>
std::vector<double> sticky_outputs(int threads, const M& model, long& steps) {
  SolverConfig cfg = goal_config();
  cfg.rollouts = 60;
  cfg.iterations = 3;
  cfg.caching_fraction = 0.2;
  cfg.record_rollouts = true;
  cfg.threads = threads;
  Solver<M, GoalCost> solver(model, GoalCost{1.0}, cfg);
  Eigen::Vector2d x(0.0, 0.0);
  std::vector<double> out;
  StickyIntegrator::steps = 0;
  for (int i = 0; i < 5; ++i) {
    solver.update(x, 0.05 * i, 0.05 * i + 0.15);
    EXPECT_EQ(solver.hold_steps(), 3u);
    for (const auto& u : solver.inputs()) out.push_back(u[0]);
    for (const auto& s : solver.rollout()) out.insert(out.end(), {s[0], s[1]});
    out.push_back(solver.rollout_cost());
    for (std::size_t k = 0; k < 60; ++k) {
      out.push_back(solver.costs()[k]);
      for (const auto& s : solver.sample_states(k)) out.push_back(s[1]);
    }
    x += Eigen::Vector2d(0.01, 0.02);
  }
  steps = StickyIntegrator::steps;
  return out;
}

TEST(Solver, StartsTheRolloutsOfASnapshotModelAfterTheHeldStepsToTheBit) {
  long plain_steps = 0, shared_steps = 0, failing_steps = 0;
  const std::vector<double> plain = sticky_outputs(1, StickyIntegrator{}, plain_steps);
  for (int threads : {1, 3}) {
    EXPECT_TRUE(bitwise_equal(plain, sticky_outputs(threads, StickyWithSnapshots{}, shared_steps)))
        << threads << " threads";
    // Each worker runs the 3 held steps once per update instead of once per rollout.
    EXPECT_LT(shared_steps, plain_steps - 5 * 3 * (3 * 60 - 2 * threads));
    StickyWithSnapshots failing;
    failing.can_save = false;  // the solver must roll out from x0 then
    EXPECT_TRUE(bitwise_equal(plain, sticky_outputs(threads, failing, failing_steps)));
  }
}

/// StickyWithSnapshots whose first step on a thread other than `main_thread` after `claimed`
/// is cleared stops (as a thread the system has descheduled: blocked, getting no CPU time)
/// until `released`, or a 60 s way out. Meanwhile the caller's first step after `claimed` is
/// cleared waits (30 s at most) until a worker has stopped: every step of an update's first
/// iteration is inside the pool's call, and the caller's own block holds it there, so a worker
/// surely reaches a rollout of its own instead of the caller doing them all first.
struct StallingSticky : StickyWithSnapshots {
  static inline std::thread::id main_thread;
  static inline std::atomic<bool> claimed{true}, stalled{false}, released{false}, gave_up{false};
  static inline std::atomic<bool> caller_waits{false}, no_worker{false};
  static inline std::mutex mutex;
  static inline std::condition_variable wake;  // on stalled and on released
  void step(const Input& u, double dt) {
    using namespace std::chrono_literals;
    bool expected = false;
    if (std::this_thread::get_id() == main_thread) {
      if (caller_waits.exchange(false)) {
        std::unique_lock lock(mutex);
        if (!wake.wait_for(lock, 30s, [] { return stalled.load(); })) no_worker = true;
      }
    } else if (claimed.compare_exchange_strong(expected, true)) {
      std::unique_lock lock(mutex);
      stalled = true;
      wake.notify_all();
      if (!wake.wait_for(lock, 60s, [] { return released.load(); })) gave_up = true;
    }
    StickyWithSnapshots::step(u, dt);
  }
  /// Lets a stopped worker go.
  static void release() {
    {
      std::lock_guard lock(mutex);
      released = true;
    }
    wake.notify_all();
  }
};

/// Five updates with record_rollouts, caching, a control cost and a hold window; every output.
template <class M>
std::vector<double> stall_outputs(int threads, const M& model, bool stall) {
  SolverConfig cfg = goal_config();
  cfg.rollouts = 60;
  cfg.iterations = 3;
  cfg.caching_fraction = 0.2;
  cfg.control_cost_lambda = 0.1;
  cfg.record_rollouts = true;
  cfg.threads = threads;
  std::vector<double> out;
  {
    Solver<M, GoalCost> solver(model, GoalCost{1.0}, cfg);
    Eigen::Vector2d x(0.0, 0.0);
    for (int i = 0; i < 5; ++i) {
      if (stall && i == 1) {  // the next step off the caller stops, the caller's waits for it
        StallingSticky::claimed = false;
        StallingSticky::caller_waits = true;
      }
      solver.update(x, 0.05 * i, 0.05 * i + 0.15);
      for (const auto& u : solver.inputs()) out.push_back(u[0]);
      for (const auto& st : solver.rollout()) out.insert(out.end(), {st[0], st[1]});
      out.push_back(solver.rollout_cost());
      for (std::size_t k = 0; k < 60; ++k) {
        out.push_back(solver.costs()[k]);
        out.push_back(solver.weights()[k]);
        for (const auto& u : solver.sample_inputs(k)) out.push_back(u[0]);
        for (const auto& st : solver.sample_states(k)) out.push_back(st[1]);
      }
      x += Eigen::Vector2d(0.01, 0.02);
    }
    StallingSticky::claimed = true;  // no stall in later runs unless asked
    StallingSticky::caller_waits = false;
    StallingSticky::release();  // before the solver waits for it
  }
  return out;
}

// One thread stops inside a rollout and stays stopped for the next updates: the caller runs
// its block again (a backup) and the updates go on without it, to the same bits as one thread;
// once let go, its stale rollout is dropped. Without backups the update would wait for the
// stopped thread, which waits for the updates to end: the 60 s way out then fails the test.
TEST(Solver, GivesTheSameResultWhenAThreadStopsInsideARollout) {
  StallingSticky::main_thread = std::this_thread::get_id();
  const std::vector<double> alone = stall_outputs(1, StickyWithSnapshots{}, false);
  for (int threads : {2, 3}) {
    StallingSticky::stalled = false;
    StallingSticky::released = false;
    StallingSticky::gave_up = false;
    StallingSticky::no_worker = false;
    EXPECT_TRUE(bitwise_equal(alone, stall_outputs(threads, StallingSticky{}, true)))
        << threads << " threads";
    EXPECT_FALSE(StallingSticky::gave_up.load()) << "an update waited for the stopped thread";
    EXPECT_FALSE(StallingSticky::no_worker.load())
        << threads << " threads: no worker reached a rollout within 30 s";
    EXPECT_TRUE(StallingSticky::stalled.load()) << threads << " threads: no thread stopped";
  }
}

}  // namespace
}  // namespace amppi
