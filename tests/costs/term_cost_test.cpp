// TermCost: named weighted terms, per-term values, stage-only terms, mode switches by name.
#include "amppi/costs/term_cost.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>

#include "amppi/core/concepts.hpp"

namespace {

struct State {
  double position = 0.0;
  double speed = 0.0;
};
using Input = Eigen::Matrix<double, 1, 1>;

struct ToyModel {
  using State = ::State;
  using Input = ::Input;
  State x;
  void reset(const State& s) { x = s; }
  void step(const Input& u, double dt) {
    x.position += x.speed * dt;
    x.speed += u[0] * dt;
  }
  const State& state() const { return x; }
};

struct Distance {
  static constexpr std::string_view name = "distance";
  double goal = 1.0;
  double operator()(const State& x) const { return (x.position - goal) * (x.position - goal); }
};
struct Speed {
  static constexpr std::string_view name = "speed";
  double operator()(const State& x) const { return x.speed * x.speed; }
};
struct Effort {  // stage-only: needs the input
  static constexpr std::string_view name = "effort";
  double operator()(const State&, const Input& u, double t) const { return u[0] * u[0] + 0 * t; }
};

struct Broken {  // a term that would poison any sum
  static constexpr std::string_view name = "broken";
  double operator()(const State&) const { return std::numeric_limits<double>::quiet_NaN(); }
};

using Cost = amppi::TermCost<State, Distance, Speed, Effort>;
static_assert(amppi::CostFor<Cost, ToyModel>);
static_assert(Cost::size == 3);
static_assert(Cost::names[0] == "distance" && Cost::names[2] == "effort");
static_assert(std::is_same_v<Cost::Values, std::array<double, 3>>);
static_assert(Cost::index("speed") == 1);

TEST(TermCost, ReportsWeightedTermsThatSumToTheStageCost) {
  Cost cost;
  cost.term<Distance>().goal = 2.0;
  cost.stage_weights = {3.0, 0.5, 0.1};
  const State x{0.5, -2.0};
  const Input u = Input::Constant(4.0);
  const Cost::Values v = cost.stage_terms(x, u, 0.3);
  EXPECT_DOUBLE_EQ(v[0], 3.0 * 2.25);
  EXPECT_DOUBLE_EQ(v[1], 0.5 * 4.0);
  EXPECT_DOUBLE_EQ(v[2], 0.1 * 16.0);
  EXPECT_DOUBLE_EQ(cost.stage(x, u, 0.3), v[0] + v[1] + v[2]);
}

TEST(TermCost, TerminalUsesItsOwnWeightsAndSkipsStageOnlyTerms) {
  Cost cost;
  const State x{0.0, 1.0};
  EXPECT_EQ(cost.terminal(x), 0.0);  // terminal weights default to 0
  cost.terminal_weights = {10.0, 1.0, 100.0};
  const Cost::Values v = cost.terminal_terms(x);
  EXPECT_DOUBLE_EQ(v[0], 10.0);
  EXPECT_DOUBLE_EQ(v[1], 1.0);
  EXPECT_EQ(v[2], 0.0);
  EXPECT_DOUBLE_EQ(cost.terminal(x), 11.0);
}

TEST(TermCost, WeightsSwitchByNameAndUnknownNamesThrow) {
  Cost cost;
  cost.set_weight("speed", 0.0, 7.0);
  EXPECT_EQ(cost.stage_weights[1], 0.0);
  EXPECT_EQ(cost.terminal_weights[1], 7.0);
  cost.set_weight("distance", 2.0);
  EXPECT_EQ(cost.stage_weights[0], 2.0);
  EXPECT_EQ(cost.terminal_weights[0], 0.0);
  try {
    cost.set_weight("orthogonality", 1.0);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("orthogonality"), std::string::npos);
  }
}

TEST(TermCost, ZeroWeightTermsAreNotEvaluated) {
  // A disabled term must not poison the sum, even if it would return NaN or infinity.
  amppi::TermCost<State, Distance, Broken> cost;
  cost.stage_weights[1] = 0.0;
  EXPECT_TRUE(std::isfinite(cost.stage(State{}, Input::Zero(), 0.0)));
  EXPECT_TRUE(std::isfinite(cost.terminal(State{})));
}

TEST(TermCost, TermsAreReachableByIndexAndCopiesAreIndependent) {
  Cost a;
  a.term<0>().goal = 5.0;
  Cost b = a;
  b.term<Distance>().goal = -1.0;
  EXPECT_EQ(a.term<Distance>().goal, 5.0);
  EXPECT_EQ(std::as_const(b).term<0>().goal, -1.0);
}

}  // namespace
