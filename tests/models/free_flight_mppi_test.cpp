// MPPI on the free-flight model in closed loop: from hover to a goal 2 m away with a 90 deg yaw
// turn within 5 s of simulated time (position error < 5 cm, attitude error < 3 deg).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "amppi/core/solver.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_cost.hpp"

namespace {

using amppi::FreeFlightCost;
using amppi::FreeFlightModel;
using amppi::FreeFlightState;
using amppi::Vector6d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDt = 0.015;  // the paper's MPPI step

FreeFlightState hover_at(const Vector3d& p) {
  FreeFlightState x;
  x.body.position = p;
  x.reference.position = p;
  return x;
}

/// Closed loop as the example runs it: every planner step, update from the plant's state and
/// apply the first input to the plant (another FreeFlightModel). Returns the time at which the
/// AM got within tolerance and stayed there until `duration` (or -1).
struct FlightResult {
  double arrival_time = -1.0;
  double final_position_error = 0.0;
  double final_attitude_error_deg = 0.0;
};

FlightResult fly(const Vector3d& goal, const Matrix3d& goal_r, double duration, int threads) {
  amppi::SolverConfig cfg;
  cfg.rollouts = 40;
  cfg.steps = 66;
  cfg.dt = kDt;
  cfg.iterations = 1;
  cfg.threads = threads;
  cfg.seed = 3;
  cfg.noise_std = (Vector6d() << 0.5, 0.5, 0.5, 0.87, 0.87, 0.87).finished();  // reference.md
  cfg.input_min = (Vector6d() << -2, -2, -2, -3, -3, -3).finished();
  cfg.input_max = -cfg.input_min;
  cfg.caching_fraction = 0.3;
  FreeFlightModel plant;
  plant.reset(hover_at(Vector3d(0.0, 0.0, 1.0)));
  amppi::Solver<FreeFlightModel, FreeFlightCost> solver(plant, FreeFlightCost(goal, goal_r), cfg);
  FlightResult result;
  const int steps = static_cast<int>(std::lround(duration / kDt));
  for (int i = 0; i < steps; ++i) {
    const double t = i * kDt;
    solver.update(plant.state(), t);
    plant.step(solver.inputs().front(), kDt);
    const auto& b = plant.state().body;
    result.final_position_error = (b.position - goal).norm();
    result.final_attitude_error_deg = amppi::so3::angle_between(b.attitude, goal_r) * 180.0 / M_PI;
    const bool inside = result.final_position_error < 0.05 && result.final_attitude_error_deg < 3.0;
    if (!inside) {
      result.arrival_time = -1.0;
    } else if (result.arrival_time < 0.0) {
      result.arrival_time = t + kDt;
    }
  }
  return result;
}

TEST(FreeFlightMppi, ReachesAGoalTwoMetresAwayWithAQuarterTurnWithinFiveSeconds) {
  // Hover at (0, 0, 1) -> (2, 0, 1) with yaw 0 -> 90 deg; Table II weights; K = 40, one
  // iteration per 15 ms update (arrives at 2.0-2.2 s for every seed tried). Pass: inside 5 cm / 3
  // deg from 3 s at the latest until t = 5 s (arrival_time is the start of the last stay
  // inside, never later than 5 s by construction: the bound that tests is the 3 s).
  const auto start = std::chrono::steady_clock::now();
  const Vector3d goal(2.0, 0.0, 1.0);
  const Matrix3d goal_r = amppi::so3::exp(Vector3d(0.0, 0.0, M_PI / 2));
  const FlightResult r = fly(goal, goal_r, 5.0, 2);
  std::printf("arrived at %.3f s; at 5 s: %.4f m, %.3f deg (%.2f s wall)\n", r.arrival_time,
              r.final_position_error, r.final_attitude_error_deg,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  EXPECT_GT(r.arrival_time, 0.0);
  EXPECT_LE(r.arrival_time, 3.0);
  EXPECT_LT(r.final_position_error, 0.05);
  EXPECT_LT(r.final_attitude_error_deg, 3.0);
}

}  // namespace
