// ns per impedance-law evaluation, per free-flight model step (one 15 ms planner step with its 4
// controller periods), scalar and batched (FreeFlightModel::Batch, per rollout-step; target
// <= 150 ns on one core), and the solver's closed-loop sample-steps per second on the free-flight
// model at K = 1000, N = 66 with 1 and 2 threads, scalar or batched (target > 1e7 on 2 cores).
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <cstdint>

#include "amppi/control/impedance.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/core/solver.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_cost.hpp"
#include "free_flight_states.hpp"

namespace {

using amppi::Vector6d;
using Eigen::Vector3d;

amppi::FreeFlightState moving_state() {
  amppi::FreeFlightState x = amppi::testing::moving_state();
  x.reference.acceleration << 0.3, -0.2, 0.1, 0.0, 0.1, 0.5;
  return x;
}

void BM_ImpedanceWrench(benchmark::State& state) {
  const amppi::ImpedanceController controller;
  const amppi::FreeFlightState x = moving_state();
  amppi::RigidBodyState body = x.body;
  for (auto _ : state) {
    benchmark::DoNotOptimize(body);
    Vector6d w = controller.wrench(body, x.reference);
    benchmark::DoNotOptimize(w);
  }
}
BENCHMARK(BM_ImpedanceWrench);

void BM_RigidBodyIntegrate(benchmark::State& state) {
  const amppi::RigidBody body;
  amppi::RigidBodyState x = moving_state().body;
  const Vector6d w = body.gravity_wrench(x.attitude);
  for (auto _ : state) {
    body.integrate(x, w, Vector6d::Zero(), 1e-9);  // tiny step: the state stays put
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_RigidBodyIntegrate);

void BM_So3Exp(benchmark::State& state) {
  Vector3d phi(0.003, -0.002, 0.004);  // a controller period's rotation: the series branch
  for (auto _ : state) {
    benchmark::DoNotOptimize(phi);
    Eigen::Matrix3d r = amppi::so3::exp(phi);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_So3Exp);

/// Argument: controller substeps per planner step (4 = the paper's 250 Hz inside 15 ms).
void BM_FreeFlightStep(benchmark::State& state) {
  amppi::FreeFlightParams params;
  params.controller_substeps = static_cast<int>(state.range(0));
  amppi::FreeFlightModel model(params);
  const amppi::FreeFlightState x0 = moving_state();
  Vector6d a;
  a << 0.2, -0.1, 0.05, 0.1, 0.0, -0.2;
  std::int64_t steps = 0;
  for (auto _ : state) {
    // Restart every horizon so the state stays in its normal range, as in a rollout.
    if (steps % 66 == 0) model.reset(x0);
    model.step(a, 0.015);
    benchmark::DoNotOptimize(model.state());
    ++steps;
  }
  state.counters["ns_per_step"] = benchmark::Counter(
      static_cast<double>(steps), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FreeFlightStep)->Arg(4)->Arg(2)->Arg(1);

/// FreeFlightModel::Batch: one planner step of Batch::lanes rollouts at once (4 controller
/// periods); ns_per_step is per rollout-step, comparable with BM_FreeFlightStep/4.
void BM_FreeFlightBatchStep(benchmark::State& state) {
  using Batch = amppi::FreeFlightModel::Batch;
  const amppi::FreeFlightModel model;
  Batch batch(model);
  const amppi::FreeFlightState x0 = moving_state();
  std::array<Vector6d, Batch::lanes> a;
  std::array<const Vector6d*, Batch::lanes> u;
  for (std::size_t l = 0; l < a.size(); ++l) {
    a[l] << 0.2, -0.1 * static_cast<double>(l), 0.05, 0.1, 0.0, -0.2;
    u[l] = &a[l];
  }
  std::int64_t steps = 0;
  for (auto _ : state) {
    if (steps % 66 == 0) batch.reset(x0);
    batch.step(u, 0.015);
    benchmark::ClobberMemory();
    ++steps;
  }
  state.counters["lanes"] = Batch::lanes;
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(steps * Batch::lanes),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FreeFlightBatchStep);

void BM_FreeFlightCostStage(benchmark::State& state) {
  const amppi::FreeFlightCost cost(Vector3d(2, 0, 1), amppi::so3::exp(Vector3d(0, 0, M_PI / 2)));
  const amppi::FreeFlightState x = moving_state();
  const Vector6d u = Vector6d::Zero();
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    double c = cost.stage(x, u, 0.0);
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_FreeFlightCostStage);

/// FreeFlightCost's batched stage (amppi::BatchCostFor), all Batch::lanes lanes at once, as the
/// solver calls it after each batched step; ns_per_lane is comparable with
/// BM_FreeFlightCostStage plus the per-lane read() the scalar path needs.
void BM_FreeFlightBatchCostStage(benchmark::State& state) {
  using Batch = amppi::FreeFlightModel::Batch;
  const amppi::FreeFlightCost cost(Vector3d(2, 0, 1), amppi::so3::exp(Vector3d(0, 0, M_PI / 2)));
  const amppi::FreeFlightModel model;
  Batch batch(model);
  batch.reset(moving_state());
  std::array<Vector6d, Batch::lanes> a;
  std::array<const Vector6d*, Batch::lanes> u;
  for (std::size_t l = 0; l < a.size(); ++l) {
    a[l] << 0.2, -0.1 * static_cast<double>(l), 0.05, 0.1, 0.0, -0.2;
    u[l] = &a[l];
  }
  batch.step(u, 0.015);  // lanes apart
  std::int64_t calls = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(batch);
    auto c = cost.stage(batch, u, 0.0);
    benchmark::DoNotOptimize(c);
    ++calls;
  }
  state.counters["ns_per_lane"] =
      benchmark::Counter(static_cast<double>(calls * Batch::lanes),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FreeFlightBatchCostStage);

/// One solver update (1 iteration of K = 1000 rollouts, N = 66); reports closed-loop
/// sample-steps per second (K N per update, the model's controller periods inside each).
/// Arguments: threads, controller substeps, whether to use FreeFlightModel::Batch.
void BM_SolverFreeFlight(benchmark::State& state) {
  amppi::SolverConfig cfg;
  cfg.rollouts = 1000;
  cfg.steps = 66;
  cfg.dt = 0.015;
  cfg.iterations = 1;
  cfg.threads = static_cast<int>(state.range(0));
  cfg.noise_std = (Vector6d() << 0.5, 0.5, 0.5, 0.87, 0.87, 0.87).finished();
  cfg.input_min = (Vector6d() << -2, -2, -2, -3, -3, -3).finished();
  cfg.input_max = -cfg.input_min;
  cfg.caching_fraction = 0.0;  // every rollout is simulated: the count below is honest
  cfg.use_batch_model = state.range(2) != 0;
  amppi::FreeFlightParams params;
  params.controller_substeps = static_cast<int>(state.range(1));
  amppi::FreeFlightModel model(params);
  const amppi::FreeFlightState x0 = moving_state();
  model.reset(x0);
  const amppi::FreeFlightCost cost(Vector3d(2, 0, 1), amppi::so3::exp(Vector3d(0, 0, M_PI / 2)));
  amppi::Solver<amppi::FreeFlightModel, amppi::FreeFlightCost> solver(model, cost, cfg);
  double t = 0.0;
  for (auto _ : state) {
    solver.update(x0, t);
    t += cfg.dt;
    benchmark::DoNotOptimize(solver.inputs().data());
  }
  // K N rollout steps plus the optimal rollout's N per update.
  const double steps_per_update = (cfg.rollouts + 1.0) * cfg.steps;
  state.counters["sample_steps_per_s"] = benchmark::Counter(
      steps_per_update * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SolverFreeFlight)
    ->ArgNames({"threads", "substeps", "batch"})
    ->Args({1, 4, 0})
    ->Args({2, 4, 0})
    ->Args({1, 4, 1})
    ->Args({2, 4, 1})
    ->Args({2, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
