// Tests of amppi's write-once models: lane_math.hpp's functions (accuracy against the C
// library, a lane equal to the double to the bit) and TemplatedModel / TemplatedCost (a lane of
// the batch equals the scalar model to the bit, the solver's plan is the same through either
// path and any thread count, the pendulum swings up).
#include "amppi/core/templated_model.hpp"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "amppi/core/concepts.hpp"
#include "amppi/core/solver.hpp"
#include "pendulum_once.hpp"

namespace amppi {
namespace {

using namespace lane_math;
using testing::PendulumOnce;
using testing::SwingUpOnce;

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

std::vector<double> test_angles() {
  std::vector<double> xs;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> wide(-1e4, 1e4), narrow(-10.0, 10.0);
  for (int i = 0; i < 20000; ++i) xs.push_back(i % 2 ? wide(rng) : narrow(rng));
  for (int k = -8; k <= 8; ++k) {  // multiples of pi/4, where the reduction and the kernels meet
    const double x = k * std::numbers::pi / 4.0;
    xs.insert(xs.end(), {x, std::nextafter(x, 1e9), std::nextafter(x, -1e9)});
  }
  xs.insert(xs.end(), {0.0, -0.0, 1e-300, 5e5, -9.99e5});
  return xs;
}

TEST(LaneMath, SinAndCosAreWithinTwoUnitsInTheLastPlaceOfTheCLibrary) {
  double worst_sin = 0.0, worst_cos = 0.0;
  for (double x : test_angles()) {
    // Absolute error in units of 2^-53 (the ulp of values in [0.5, 1)), and relative error
    // where the value is not tiny.
    const double s = sin(x), c = cos(x), rs = std::sin(x), rc = std::cos(x);
    EXPECT_LE(std::abs(s - rs), 2.5e-16) << x;
    EXPECT_LE(std::abs(c - rc), 2.5e-16) << x;
    if (std::abs(rs) > 1e-3) worst_sin = std::max(worst_sin, std::abs(s - rs) / std::abs(rs));
    if (std::abs(rc) > 1e-3) worst_cos = std::max(worst_cos, std::abs(c - rc) / std::abs(rc));
  }
  EXPECT_LE(worst_sin, 4.5e-16);  // two ulp
  EXPECT_LE(worst_cos, 4.5e-16);
}

TEST(LaneMath, WrapAngleMovesWholeTurnsIntoMinusPiToPi) {
  for (double a : test_angles()) {
    const double w = wrap_angle(a);
    EXPECT_GE(w, -std::numbers::pi - 1e-12) << a;
    EXPECT_LT(w, std::numbers::pi + 1e-12) << a;
    const double turns = (a - w) / (2.0 * std::numbers::pi);
    EXPECT_NEAR(turns, std::round(turns), 1e-9) << a;
  }
}

// Equal bits, or both NaN (a NaN's payload is not part of the contract).
bool same_value(double a, double b) {
  return same_bits(a, b) || (std::isnan(a) && std::isnan(b));
}

// Every lane of every lane_math function equals the double's result, at widths of one chunk,
// several chunks and less than a chunk (Lanes<W> holds register-sized chunks: two or four
// doubles), on angles and on the values where selects differ: signed zeros, infinities, NaN.
template <int W>
void expect_every_lane_equals_the_double() {
  std::vector<double> xs = test_angles();
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double special : {0.0, -0.0, inf, -inf, nan, -1.0, 2.0, 1.0, 3.0}) {
    xs.insert(xs.begin(), special);
  }
  for (std::size_t i = 0; i + W <= xs.size(); i += W) {
    Lanes<W> a, b;
    for (int l = 0; l < W; ++l) {
      a.set(l, xs[i + static_cast<std::size_t>(l)]);
      b.set(l, xs[xs.size() - 1 - i - static_cast<std::size_t>(l)] + 0.5);
    }
    const Lanes<W> s = sin(a), c = cos(a), w = wrap_angle(a), q = a / b, m = min(a, b),
                   M = max(a, b), r = abs(a), k = clamp(a, -1.0, 2.0), p = a * b - a;
    for (int l = 0; l < W; ++l) {
      const double x = a.get(l), y = b.get(l);
      ASSERT_TRUE(same_value(s.get(l), sin(x))) << W << " lanes, x = " << x;
      ASSERT_TRUE(same_value(c.get(l), cos(x))) << W << " lanes, x = " << x;
      ASSERT_TRUE(same_value(w.get(l), wrap_angle(x))) << W << " lanes, x = " << x;
      ASSERT_TRUE(same_value(q.get(l), x / y)) << W << " lanes, x = " << x;
      ASSERT_TRUE(same_value(m.get(l), min(x, y))) << W << " lanes, x = " << x << ", y = " << y;
      ASSERT_TRUE(same_value(M.get(l), max(x, y))) << W << " lanes, x = " << x << ", y = " << y;
      ASSERT_TRUE(same_value(r.get(l), abs(x))) << W << " lanes, x = " << x;
      ASSERT_TRUE(same_value(k.get(l), clamp(x, -1.0, 2.0))) << W << " lanes, x = " << x;
      ASSERT_TRUE(same_value(p.get(l), x * y - x)) << W << " lanes, x = " << x;
    }
  }
}

TEST(LaneMath, EveryLaneEqualsTheDoubleToTheBit) {
  expect_every_lane_equals_the_double<1>();
  expect_every_lane_equals_the_double<2>();
  expect_every_lane_equals_the_double<4>();
  expect_every_lane_equals_the_double<8>();
  expect_every_lane_equals_the_double<16>();
}

TEST(LaneMath, SelectsKeepTheDoublesRulesForNanAndSignedZeros) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Lanes<8> a = Lanes<8>::broadcast(1.0), b = Lanes<8>::broadcast(-0.0);
  a.set(5, nan);  // a lane of the second chunk
  b.set(6, nan);
  const Lanes<8> m = min(a, b), M = max(a, b), k = clamp(a, -0.0, 0.5);
  EXPECT_TRUE(std::isnan(m.get(5)));   // min(NaN, y) = NaN: the first argument
  EXPECT_EQ(m.get(6), 1.0);            // min(x, NaN) = x
  EXPECT_TRUE(std::signbit(m.get(0)));  // min(1, -0) = -0
  EXPECT_TRUE(std::isnan(M.get(5)));
  EXPECT_EQ(M.get(6), 1.0);
  EXPECT_TRUE(std::isnan(k.get(5)));  // clamp keeps NaN
  EXPECT_EQ(k.get(0), 0.5);
  EXPECT_EQ(Lanes<8>::chunks * Lanes<8>::chunk_width, 8);
}

static_assert(Model<PendulumOnce> && BatchModel<PendulumOnce>);
static_assert(CostFor<SwingUpOnce, PendulumOnce> && BatchCostFor<SwingUpOnce, PendulumOnce>);

TEST(TemplatedModel, EachLaneOfTheBatchIsTheScalarModelToTheBit) {
  constexpr auto lanes = static_cast<std::size_t>(PendulumOnce::Batch::lanes);
  PendulumOnce model;
  PendulumOnce::Batch batch(model);
  const SwingUpOnce cost;
  const PendulumOnce::State x0(3.0, -0.5);
  std::array<PendulumOnce, lanes> scalar;
  for (auto& s : scalar) s.reset(x0);
  batch.reset(x0);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> torque(0.0, 2.0);
  std::array<PendulumOnce::Input, lanes> u;
  std::array<const PendulumOnce::Input*, lanes> pointers{};
  for (std::size_t l = 0; l < lanes; ++l) pointers[l] = &u[l];
  for (int step = 0; step < 300; ++step) {
    for (auto& ul : u) ul[0] = torque(rng);
    batch.step(pointers, 0.05);
    const std::array<double, lanes> lane_costs = cost.stage(batch, pointers, 0.0);
    for (std::size_t l = 0; l < lanes; ++l) {
      scalar[l].step(u[l], 0.05);
      PendulumOnce::State xl;
      batch.read(static_cast<int>(l), xl);
      ASSERT_TRUE(same_bits(xl[0], scalar[l].state()[0]) && same_bits(xl[1], scalar[l].state()[1]))
          << "step " << step << ", lane " << l;
      ASSERT_TRUE(same_bits(lane_costs[l], cost.stage(scalar[l].state(), u[l], 0.0)));
    }
  }
}

SolverConfig pendulum_config(int threads, bool batch) {
  SolverConfig cfg;
  cfg.rollouts = 600;  // above the solver's threshold for parallel block phases
  cfg.steps = 15;
  cfg.dt = 0.05;
  cfg.threads = threads;
  cfg.use_batch_model = batch;
  cfg.noise_std = Eigen::VectorXd::Constant(1, 1.0);
  cfg.input_min = Eigen::VectorXd::Constant(1, -2.0);
  cfg.input_max = Eigen::VectorXd::Constant(1, 2.0);
  cfg.caching_fraction = 0.1;
  return cfg;
}

// The closed loop of the swing-up: the first input applied to the true pendulum, 150 steps.
std::vector<PendulumOnce::Input> swing_up(const SolverConfig& cfg, double* best_angle) {
  Solver<PendulumOnce, SwingUpOnce> solver(PendulumOnce{}, SwingUpOnce{}, cfg);
  PendulumOnce plant;
  plant.reset(PendulumOnce::State(std::numbers::pi, 0.0));
  std::vector<PendulumOnce::Input> applied;
  double best = 10.0;
  for (int k = 0; k < 150; ++k) {
    solver.update(plant.state(), k * cfg.dt);
    applied.push_back(solver.inputs().front());
    plant.step(applied.back(), cfg.dt);
    best = std::min(best, std::abs(wrap_angle(plant.state()[0])));
  }
  if (best_angle) *best_angle = best;
  return applied;
}

TEST(TemplatedModel, TheSolverPlansTheSameThroughEitherPathAndAnyThreadCount) {
  double best = 10.0;
  const auto reference = swing_up(pendulum_config(1, false), &best);
  EXPECT_LT(best, 0.1);  // it swings up: within 0.1 rad of upright at some point
  for (int threads : {1, 2}) {
    const auto batched = swing_up(pendulum_config(threads, true), nullptr);
    ASSERT_EQ(batched.size(), reference.size());
    for (std::size_t k = 0; k < reference.size(); ++k) {
      ASSERT_TRUE(same_bits(batched[k][0], reference[k][0])) << threads << " threads, step " << k;
    }
  }
}

}  // namespace
}  // namespace amppi
