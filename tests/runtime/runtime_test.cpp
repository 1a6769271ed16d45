// Tests of the planning-and-control runtime on the free-flight model: release rate, the hold
// window's continuity, late optimizations, mode transitions, validation, and real time.
#include "amppi/runtime/runtime.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_cost.hpp"

namespace amppi::runtime {
namespace {

using FlightRuntime = Runtime<FreeFlightModel, FreeFlightCost, FreeFlightPlant>;

SolverConfig planner_config() {
  SolverConfig cfg;
  cfg.rollouts = 64;
  cfg.steps = 40;
  cfg.dt = 0.015;
  cfg.iterations = 2;
  cfg.noise_std = (Eigen::VectorXd(6) << 0.5, 0.5, 0.5, 0.9, 0.9, 0.9).finished();
  cfg.input_min = Eigen::VectorXd::Constant(6, -3.0);
  cfg.input_max = Eigen::VectorXd::Constant(6, 3.0);
  cfg.caching_fraction = 0.3;
  cfg.smoothing_window = 11;
  return cfg;
}

struct Fixture {
  FreeFlightModel model;
  FreeFlightPlant plant;
  Planner<FreeFlightModel, FreeFlightCost> planner{model, FreeFlightCost{}, planner_config()};
  Eigen::Vector3d goal{1.0, 0.0, 0.0};
  ModeMachine<FreeFlightState> modes;
  FlightRuntime::CostForMode cost_for_mode = [this](Mode m, double, const FreeFlightState&) {
    return FreeFlightCost(m == Mode::retreat ? Eigen::Vector3d::Zero() : goal,
                          Eigen::Matrix3d::Identity());
  };
};

TEST(Runtime, ReleasesAtTheConfiguredRateWithAContinuousReference) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 2.0;
  cfg.fixed_latency = 0.04;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  const RunSummary s = runtime.simulate();
  ASSERT_EQ(s.release_times.size(), 20u);  // 0.1, 0.2, ..., 2.0
  for (std::size_t i = 0; i < s.release_times.size(); ++i) {
    EXPECT_NEAR(s.release_times[i], 0.1 * static_cast<double>(i + 1), 1e-9);
  }
  EXPECT_EQ(s.late, 0);
  // The hold window makes the new trajectory start where the old one is at the release.
  EXPECT_LT(s.max_position_jump, 1e-9);
  EXPECT_LT(s.max_attitude_jump, 1e-9);
  // And it flies towards the goal.
  EXPECT_GT(f.plant.body().position.x(), 0.3);
}

TEST(Runtime, IsDeterministicOnTheSimulatedClock) {
  RuntimeConfig cfg;
  cfg.duration = 1.0;
  Fixture a, b;
  FlightRuntime ra(a.planner, a.plant, a.model.controller(), a.modes, a.cost_for_mode, cfg);
  FlightRuntime rb(b.planner, b.plant, b.model.controller(), b.modes, b.cost_for_mode, cfg);
  ra.simulate();
  rb.simulate();
  EXPECT_EQ(a.plant.body().position, b.plant.body().position);
  EXPECT_EQ(a.plant.body().attitude, b.plant.body().attitude);
}

TEST(Runtime, LateOptimizationKeepsThePreviousTrajectory) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 1.5;
  cfg.fixed_latency = 0.04;
  // Plan 4 takes 0.3 s: far past the release it was held for.
  cfg.latency_function = [](std::uint64_t seq, double) { return seq == 4 ? 0.3 : 0.04; };
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  std::vector<PlanRecord> plans;
  std::vector<ReleaseRecord> releases;
  runtime.on_plan = [&](const PlanRecord& p) { plans.push_back(p); };
  runtime.on_release = [&](const ReleaseRecord& r) { releases.push_back(r); };
  const RunSummary s = runtime.simulate();
  EXPECT_EQ(s.late, 1);
  const auto late = std::find_if(plans.begin(), plans.end(),
                                 [](const PlanRecord& p) { return p.outcome == PlanOutcome::late; });
  ASSERT_NE(late, plans.end());
  EXPECT_EQ(late->sequence, 4u);
  // No release while plan 4 was computing: the controller kept the last trajectory.
  for (const auto& r : releases) {
    EXPECT_FALSE(r.time > late->release_time + 1e-9 && r.time < late->ready_time - 1e-9)
        << "released at " << r.time;
    EXPECT_NE(r.sequence, 4u);
  }
  // After the rewind the next releases are continuous again.
  EXPECT_LT(s.max_position_jump, 1e-9);
  EXPECT_GE(s.released, 10);
}

TEST(Runtime, ModeTransitionsFollowTheirCriteria) {
  Fixture f;
  ModeRule<FreeFlightState> approach;
  approach.criterion = [&](const FreeFlightState& x, double) {
    return (x.body.position - f.goal).norm() < 0.05;
  };
  approach.hold_time = 0.2;
  approach.max_time = 8.0;
  ModeRule<FreeFlightState> interaction;
  interaction.max_time = 0.5;  // by time
  ModeRule<FreeFlightState> retreat;
  retreat.criterion = [](const FreeFlightState& x, double) { return x.body.position.norm() < 0.05; };
  retreat.max_time = 8.0;
  f.modes = ModeMachine<FreeFlightState>(approach, interaction, retreat);
  RuntimeConfig cfg;
  cfg.duration = 20.0;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  const RunSummary s = runtime.simulate();
  const auto& tr = f.modes.transitions();
  ASSERT_EQ(tr.size(), 3u);
  EXPECT_EQ(tr[0].reason, "criterion");
  EXPECT_EQ(tr[1].reason, "time");
  EXPECT_NEAR(tr[1].time - tr[0].time, 0.5, 0.0041);  // within one controller period
  EXPECT_EQ(tr[2].reason, "criterion");
  EXPECT_EQ(f.modes.mode(), Mode::done);
  EXPECT_NEAR(s.end_time, tr[2].time, 1e-9);  // stop_when_done
  EXPECT_LT(f.plant.body().position.norm(), 0.06);
}

TEST(Runtime, DisturbancePushesTheEndEffector) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 1.0;
  cfg.disturbances = {{0.2, 0.6, Eigen::Vector3d(0.0, 0.0, 20.0)}};
  int disturbed_ticks = 0;
  double zmax = 0.0;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  runtime.on_tick = [&](const TickRecord<FreeFlightState>& r) {
    if (r.disturbed) ++disturbed_ticks;
    zmax = std::max(zmax, r.estimate.body.position.z());
  };
  runtime.simulate();
  EXPECT_NEAR(disturbed_ticks, 100, 1);  // 0.4 s at 250 Hz
  EXPECT_GT(zmax, 0.05);  // lifted against the impedance
}

TEST(Runtime, RejectsBadConfiguration) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.rates.controller = 300.0;  // not a divisor of 1 kHz
  EXPECT_THROW(FlightRuntime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg),
               std::invalid_argument);
  cfg = {};
  cfg.duration = -1.0;
  try {
    FlightRuntime r(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("duration"), std::string::npos);
  }
}

TEST(Runtime, RunsInRealTime) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 1.0;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  const RunSummary s = runtime.run_realtime();
  // Timing is the benchmark's business; here: it ran, released and stayed finite.
  EXPECT_GT(s.plans, 0);
  EXPECT_GT(s.released, 0);
  EXPECT_TRUE(f.plant.body().all_finite());
}

}  // namespace
}  // namespace amppi::runtime
