// The solver on the Bullet worlds: one model copy per thread gives the same optimum for 1 and 2
// threads, bit for bit (each rollout starts from reset(x0), so it does not matter which copy
// ran it), and a few updates from the hooked state pull the door open in the optimal rollout.
#include <numbers>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "amppi/core/solver.hpp"
#include "amppi/costs/interaction.hpp"
#include "scenes.hpp"

namespace amppi {
namespace {

SolverConfig door_config(int threads) {
  SolverConfig c;
  c.rollouts = 12;
  c.steps = 30;
  c.dt = 0.015;
  c.iterations = 2;
  c.threads = threads;
  c.seed = 5;
  c.noise_std = (Eigen::VectorXd(6) << 0.5, 0.5, 0.5, 0.87, 0.87, 0.87).finished();
  c.input_min = (Eigen::VectorXd(6) << -2, -2, -2, -3, -3, -3).finished();
  c.input_max = -c.input_min;
  c.caching_fraction = 0.3;
  c.inverse_temperature = 20.0;
  return c;
}

TEST(BulletSolver, OneAndTwoThreadsGiveTheSameOptimum) {
  DoorWorld model;
  const InteractionState x0 = testing::hooked_door_state(model);
  model.reset(x0);
  Solver<DoorWorld, DoorCost> one(model, DoorCost{}, door_config(1));
  Solver<DoorWorld, DoorCost> two(model, DoorCost{}, door_config(2));
  for (int u = 0; u < 2; ++u) {
    one.update(x0, 0.015 * u);
    two.update(x0, 0.015 * u);
    ASSERT_EQ(one.inputs().size(), two.inputs().size());
    for (std::size_t i = 0; i < one.inputs().size(); ++i) {
      ASSERT_EQ(one.inputs()[i], two.inputs()[i]) << "update " << u << ", step " << i;
    }
    EXPECT_EQ(one.rollout_cost(), two.rollout_cost());
    EXPECT_TRUE(std::isfinite(one.rollout_cost()));
  }
}

TEST(BulletSolver, OptimisedRolloutOpensTheDoor) {
  DoorWorld model;
  const InteractionState x0 = testing::hooked_door_state(model);
  model.reset(x0);
  SolverConfig c = door_config(2);
  c.rollouts = 20;
  c.steps = 66;
  c.iterations = 4;
  Solver<DoorWorld, DoorCost> solver(model, DoorCost{}, c);
  for (int u = 0; u < 3; ++u) solver.update(x0, 0.0);
  // From the hooked start, the planner's best rollout pulls: the door is open at the horizon.
  EXPECT_GT(solver.rollout().back().object_angle, 0.05);
}

TEST(BulletSolver, ValveWorldRunsInTheSolver) {
  ValveWorld model;
  const InteractionState x0 = testing::hooked_valve_state(model);
  model.reset(x0);
  ValveCost cost;
  cost.term<ObjectCost>().reference = 1.0;
  cost.term<PoseCost>().goal_attitude = x0.body.attitude;
  SolverConfig c = door_config(2);
  c.input_min = (Eigen::VectorXd(6) << -4, -4, -4, -1, -1, -1).finished();
  c.input_max = -c.input_min;
  Solver<ValveWorld, ValveCost> solver(model, cost, c);
  solver.update(x0, 0.0);
  EXPECT_TRUE(std::isfinite(solver.rollout_cost()));
  EXPECT_EQ(solver.rollout().size(), 31u);
}

}  // namespace
}  // namespace amppi
