// FreeFlightModel::Batch against the scalar FreeFlightModel, the same template on lanes and on
// doubles: every lane follows its own scalar model (to the bit without fused multiply-adds),
// whatever its neighbours do, for the paper's gains, full gains, a wrench limit, an external
// wrench and fast turns (the trigonometric branch of Exp); FreeFlightCost's batched stage cost
// against its scalar one; and the solver gives the same plan through either path.
#include "amppi/models/free_flight.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

#include "amppi/core/concepts.hpp"
#include "amppi/core/solver.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight_cost.hpp"
#include "free_flight_states.hpp"

namespace {

using amppi::FreeFlightModel;
using amppi::FreeFlightParams;
using amppi::FreeFlightState;
using amppi::Vector6d;
using Eigen::Vector3d;
using Batch = FreeFlightModel::Batch;
constexpr int kLanes = Batch::lanes;

static_assert(amppi::BatchModel<FreeFlightModel>);
static_assert(kLanes >= 2, "the tests need two lanes to show they do not mix");

constexpr double kDt = 0.015;

// Fused multiply-adds (-march with FMA) round a * b + c once where the scalar code may round
// twice, so lanes and scalar models then agree only to rounding.
#if defined(__FMA__)
constexpr double kTolerance = 1e-12;
#else
constexpr double kTolerance = 0.0;
#endif

using amppi::testing::moving_state;

/// Lane l's input at step i: a different sequence per lane.
Vector6d input(int lane, int i, double scale = 1.0) {
  Vector6d a;
  a << std::sin(0.2 * i + lane), -0.5 + 0.1 * lane, 0.3 * std::cos(0.1 * i), 0.2 * lane,
      -0.4 * std::sin(0.3 * i + 2.0 * lane), 1.0 - 0.3 * lane;
  return scale * a;
}

double max_difference(const FreeFlightState& a, const FreeFlightState& b) {
  const auto d = [](const auto& x, const auto& y) { return (x - y).cwiseAbs().maxCoeff(); };
  return std::max({d(a.body.position, b.body.position), d(a.body.attitude, b.body.attitude),
                   d(a.body.linear_velocity, b.body.linear_velocity),
                   d(a.body.angular_velocity, b.body.angular_velocity),
                   d(a.reference.position, b.reference.position),
                   d(a.reference.attitude, b.reference.attitude),
                   d(a.reference.linear_velocity, b.reference.linear_velocity),
                   d(a.reference.angular_velocity, b.reference.angular_velocity),
                   d(a.reference.acceleration, b.reference.acceleration)});
}

/// Steps a batch and one scalar model per lane side by side for `steps` steps from x0; returns
/// the largest difference seen in any lane.
double run_side_by_side(const FreeFlightModel& model, const FreeFlightState& x0, int steps,
                        double input_scale = 1.0) {
  Batch batch(model);
  batch.reset(x0);
  std::array<FreeFlightModel, kLanes> scalar;
  scalar.fill(model);
  for (auto& m : scalar) m.reset(x0);
  std::array<Vector6d, kLanes> a;
  std::array<const Vector6d*, kLanes> u;
  double worst = 0.0;
  FreeFlightState lane_state;
  for (int i = 0; i < steps; ++i) {
    for (int l = 0; l < kLanes; ++l) {
      a[static_cast<std::size_t>(l)] = input(l, i, input_scale);
      u[static_cast<std::size_t>(l)] = &a[static_cast<std::size_t>(l)];
      scalar[static_cast<std::size_t>(l)].step(a[static_cast<std::size_t>(l)], kDt);
    }
    batch.step(u, kDt);
    for (int l = 0; l < kLanes; ++l) {
      batch.read(l, lane_state);
      EXPECT_TRUE(lane_state.all_finite());
      worst = std::max(worst, max_difference(lane_state, scalar[static_cast<std::size_t>(l)].state()));
    }
  }
  return worst;
}

TEST(FreeFlightBatch, EveryLaneFollowsItsScalarModelWithThePapersGains) {
  EXPECT_LE(run_side_by_side(FreeFlightModel(), moving_state(), 66), kTolerance);
}

TEST(FreeFlightBatch, FullGainsWrenchLimitExternalWrenchAndSubsteps) {
  FreeFlightParams p;
  p.controller_substeps = 3;
  p.impedance.stiffness(0, 4) = p.impedance.stiffness(4, 0) = 2.0;  // coupled, still SPD
  p.impedance.virtual_inertia = amppi::ImpedanceParams::block_diagonal(3.0, 0.1);
  p.impedance.wrench_limit = (Vector6d() << 60, 60, 60, 2, 2, 1).finished();
  p.impedance.transport_feedforward = false;
  FreeFlightModel model(p);
  model.set_external_wrench((Vector6d() << 1.0, -2.0, 0.5, 0.05, 0.0, -0.1).finished());
  // The full gains' rows are summed by the same template in both: exact too.
  EXPECT_LE(run_side_by_side(model, moving_state(), 66), kTolerance);
}

TEST(FreeFlightBatch, FastTurnsTakeTheTrigonometricBranchPerLane) {
  // Inputs scaled so that the rates pass 30 rad/s: |omega| h beyond the series' range of Exp.
  FreeFlightState x0 = moving_state();
  x0.body.angular_velocity = Vector3d(0.0, 0.0, 40.0);
  x0.reference.angular_velocity = Vector3d(0.0, 0.0, 40.0);
  EXPECT_LE(run_side_by_side(FreeFlightModel(), x0, 20, 5.0), kTolerance);
}

TEST(FreeFlightBatch, ResetStartsEveryLaneFromTheGivenStateExactly) {
  Batch batch{FreeFlightModel()};
  const FreeFlightState x0 = moving_state();
  std::array<Vector6d, kLanes> a;
  std::array<const Vector6d*, kLanes> u;
  for (int l = 0; l < kLanes; ++l) {
    a[static_cast<std::size_t>(l)] = input(l, 3);
    u[static_cast<std::size_t>(l)] = &a[static_cast<std::size_t>(l)];
  }
  batch.reset(x0);
  for (int i = 0; i < 10; ++i) batch.step(u, kDt);
  batch.reset(x0);
  FreeFlightState x;
  for (int l = 0; l < kLanes; ++l) {
    batch.read(l, x);
    EXPECT_EQ(max_difference(x, x0), 0.0);
  }
}

amppi::SolverConfig free_flight_config() {
  amppi::SolverConfig cfg;
  cfg.rollouts = 203;  // not a multiple of the lanes: the last batch is short
  cfg.steps = 40;
  cfg.dt = kDt;
  cfg.iterations = 2;
  cfg.caching_fraction = 0.1;
  cfg.noise_std = (Vector6d() << 0.5, 0.5, 0.5, 0.87, 0.87, 0.87).finished();
  cfg.input_min = (Vector6d() << -2, -2, -2, -3, -3, -3).finished();
  cfg.input_max = -cfg.input_min;
  return cfg;
}

TEST(FreeFlightBatch, SolverGivesTheSamePlanThroughTheBatchOrScalarModels) {
  const amppi::FreeFlightCost cost(Vector3d(2, 0, 1), amppi::so3::exp(Vector3d(0, 0, 1.5)));
  FreeFlightState x0;
  x0.body.position.z() = 1.0;
  x0.reference.position.z() = 1.0;
  std::vector<Vector6d> reference;
  for (bool use_batch : {false, true}) {
    for (int threads : {1, 3}) {
      amppi::SolverConfig cfg = free_flight_config();
      cfg.use_batch_model = use_batch;
      cfg.threads = threads;
      amppi::Solver<FreeFlightModel, amppi::FreeFlightCost> solver(FreeFlightModel(), cost, cfg);
      for (int u = 0; u < 3; ++u) solver.update(x0, u * kDt);
      if (reference.empty()) {
        reference = solver.inputs();
        continue;
      }
      ASSERT_EQ(solver.inputs().size(), reference.size());
      for (std::size_t i = 0; i < reference.size(); ++i) {
        if (kTolerance == 0.0) {
          EXPECT_EQ(solver.inputs()[i], reference[i]) << "step " << i << ", batch " << use_batch
                                                      << ", threads " << threads;
        } else {
          // With FMA the two paths may part in the last bits, which the weights then amplify.
          EXPECT_LE((solver.inputs()[i] - reference[i]).cwiseAbs().maxCoeff(), 1e-3);
        }
      }
    }
  }
}

static_assert(amppi::BatchCostFor<amppi::FreeFlightCost, FreeFlightModel>);

/// Every lane's batched stage cost against the scalar stage cost of the state read() gives.
void expect_batched_stage_matches_scalar(const amppi::FreeFlightCost& cost, const Batch& batch,
                                         const std::array<const Vector6d*, kLanes>& u, double t) {
  const std::array<double, kLanes> batched = cost.stage(batch, u, t);
  for (int l = 0; l < kLanes; ++l) {
    FreeFlightState x;
    batch.read(l, x);
    const double scalar = cost.stage(x, *u[l], t);
    if (kTolerance == 0.0) {
      EXPECT_EQ(batched[l], scalar) << "lane " << l;
    } else {
      EXPECT_NEAR(batched[l], scalar, 1e-12 * std::abs(scalar)) << "lane " << l;
    }
  }
}

TEST(FreeFlightBatch, BatchedStageCostEqualsTheScalarStageCostInEveryLane) {
  // Lanes under their own inputs, starting 170 degrees from the goal attitude (cos < 0: atan2's
  // other quadrant), with every term on and with terms switched off.
  const Eigen::Matrix3d goal_attitude =
      moving_state().body.attitude * amppi::so3::exp(Vector3d(2.97, 0.0, 0.0));
  amppi::FreeFlightCost cost(Vector3d(2, -1, 1.5), goal_attitude);
  cost.reference_acceleration().weights << 0.1, 0.2, 0.3, 0.01, 0.02, 0.03;
  FreeFlightModel model;
  Batch batch(model);
  batch.reset(moving_state());
  std::array<Vector6d, kLanes> inputs;
  std::array<const Vector6d*, kLanes> u;
  for (int l = 0; l < kLanes; ++l) u[l] = &inputs[l];
  for (int i = 0; i < 40; ++i) {
    for (int l = 0; l < kLanes; ++l) inputs[l] = input(l, i, l == 1 ? 60.0 : 3.0);
    batch.step(u, kDt);
    const double t = i * kDt;
    cost.stage_weights = {1.0, 0.5, 2.0};
    expect_batched_stage_matches_scalar(cost, batch, u, t);
    cost.stage_weights = {0.0, 1.0, 0.0};
    expect_batched_stage_matches_scalar(cost, batch, u, t);
    cost.stage_weights = {3.0, 0.0, 1.0};
    expect_batched_stage_matches_scalar(cost, batch, u, t);
  }
  FreeFlightState x;
  batch.read(0, x);
  EXPECT_GT(amppi::so3::angle_between(cost.pose().goal_attitude, x.body.attitude), M_PI / 2)
      << "lane 0 was meant to stay more than 90 degrees from the goal";
}

TEST(FreeFlightBatch, ANonFiniteLaneGivesANonFiniteBatchedCostInThatLaneOnly) {
  const amppi::FreeFlightCost cost(Vector3d(1, 0, 1), Eigen::Matrix3d::Identity());
  FreeFlightModel model;
  Batch batch(model);
  batch.reset(moving_state());
  std::array<Vector6d, kLanes> inputs;
  std::array<const Vector6d*, kLanes> u;
  for (int l = 0; l < kLanes; ++l) {
    inputs[l] = input(l, 0);
    u[l] = &inputs[l];
  }
  inputs[1][4] = std::numeric_limits<double>::quiet_NaN();  // a NaN body rate command
  batch.step(u, kDt);
  const auto stage = cost.stage(batch, u, 0.0);
  for (int l = 0; l < kLanes; ++l) EXPECT_EQ(std::isfinite(stage[l]), l != 1) << "lane " << l;
}

TEST(FreeFlightBatch, SolverRecordsTheBatchedRollouts) {
  amppi::SolverConfig cfg = free_flight_config();
  cfg.record_rollouts = true;
  const amppi::FreeFlightCost cost(Vector3d(1, 0, 1), Eigen::Matrix3d::Identity());
  FreeFlightState x0;
  amppi::Solver<FreeFlightModel, amppi::FreeFlightCost> solver(FreeFlightModel(), cost, cfg);
  solver.update(x0, 0.0);
  // Rollout 7 re-simulated by a scalar model gives the recorded states and the cost.
  FreeFlightModel model;
  model.reset(x0);
  const auto inputs = solver.sample_inputs(7);
  const auto states = solver.sample_states(7);
  double j = 0.0;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    model.step(inputs[i], kDt);
    j += cost.stage(model.state(), inputs[i], static_cast<double>(i) * kDt);
    EXPECT_LE(max_difference(states[i + 1], model.state()), kTolerance == 0.0 ? 0.0 : 1e-9);
  }
  j += cost.terminal(model.state());
  EXPECT_NEAR(solver.costs()[7], j, kTolerance == 0.0 ? 0.0 : 1e-9 * std::abs(j));
}

}  // namespace
