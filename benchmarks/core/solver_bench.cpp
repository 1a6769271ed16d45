// Rollouts and sample-steps per second of amppi::Solver against K and threads, the solver's own
// overhead per sample-step (a model whose step does nothing, 6-D input), and the pool's
// speed-up measured with the host's drift taken out (BM_PendulumInterleaved).
#include <benchmark/benchmark.h>

#include "amppi/core/solver.hpp"
#include "interleaved.hpp"
#include "pendulum_once.hpp"
#include "toy_models.hpp"

namespace {

using namespace amppi;
using namespace amppi::testing;

template <class M, class C>
void run_updates(benchmark::State& state, SolverConfig cfg, const typename M::State& x0) {
  cfg.rollouts = static_cast<int>(state.range(0));
  cfg.threads = static_cast<int>(state.range(1));
  Solver<M, C> solver(M{}, C{}, cfg);
  double t = 0.0;
  for (auto _ : state) {
    solver.update(x0, t);
    benchmark::DoNotOptimize(solver.inputs().data());
    t += cfg.dt;
  }
  const double updates = static_cast<double>(state.iterations());
  const double rollouts = updates * cfg.rollouts * cfg.iterations;
  state.counters["rollouts/s"] = benchmark::Counter(rollouts, benchmark::Counter::kIsRate);
  state.counters["sample-steps/s"] =
      benchmark::Counter(rollouts * cfg.steps, benchmark::Counter::kIsRate);
  state.counters["time/sample-step"] = benchmark::Counter(
      rollouts * cfg.steps, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

SolverConfig base_config(int inputs, double dt, int steps) {
  SolverConfig cfg;
  cfg.steps = steps;
  cfg.dt = dt;
  cfg.noise_std = Eigen::VectorXd::Constant(inputs, 1.0);
  cfg.input_min = Eigen::VectorXd::Constant(inputs, -2.0);
  cfg.input_max = Eigen::VectorXd::Constant(inputs, 2.0);
  return cfg;
}

void BM_DoubleIntegrator(benchmark::State& state) {
  run_updates<DoubleIntegrator, GoalCost>(state, base_config(1, 0.05, 30), Eigen::Vector2d::Zero());
}
void BM_Pendulum(benchmark::State& state) {
  run_updates<Pendulum, SwingUpCost>(state, base_config(1, 0.05, 15),
                                     Eigen::Vector2d(3.14, 0.0));
}
/// The same pendulum written once (TemplatedModel, TemplatedCost): rolled out 8 lanes at a time
/// (batch:1) or as a scalar model (batch:0), with amppi's sin and angle wrap.
void BM_PendulumOnce(benchmark::State& state) {
  SolverConfig cfg = base_config(1, 0.05, 15);
  cfg.use_batch_model = state.range(2) != 0;
  run_updates<PendulumOnce, SwingUpOnce>(state, cfg, Eigen::Vector2d(3.14, 0.0));
}
/// The solver's own cost: sampling, clamping, bookkeeping, weighting and the update.
void BM_Overhead6D(benchmark::State& state) {
  run_updates<NullModel6, InputCost6>(state, base_config(6, 0.015, 66), 0.0);
}

/// The pool's speed-up of `threads` threads over 1 on the pendulum, with the host's drift taken
/// out (run_interleaved: a 1-thread solver pinned to each CPU and the `threads`-thread solver in
/// alternating segments of 2 + 10 updates, a few ms at K = 1000; ratios of the medians over the
/// rounds).
void BM_PendulumInterleaved(benchmark::State& state) {
  SolverConfig cfg = base_config(1, 0.05, 15);
  cfg.rollouts = static_cast<int>(state.range(0));
  cfg.threads = 1;
  Solver<Pendulum, SwingUpCost> one(Pendulum{}, SwingUpCost{}, cfg);
  cfg.threads = static_cast<int>(state.range(1));
  Solver<Pendulum, SwingUpCost> many(Pendulum{}, SwingUpCost{}, cfg);
  const Eigen::Vector2d x0(3.14, 0.0);
  double t = 0.0;
  const auto update = [&](Solver<Pendulum, SwingUpCost>& solver) {
    solver.update(x0, t);
    benchmark::DoNotOptimize(solver.inputs().data());
    t += cfg.dt;
  };
  amppi::benchmarks::run_interleaved(
      state, cfg.threads, [&] { update(one); }, [&] { update(many); });
}
BENCHMARK(BM_PendulumInterleaved)
    ->Args({1000, 2})
    ->Args({10000, 2})
    ->ArgNames({"K", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

/// Cost of one normal draw, in streams as long as one rollout's noise (N = 66 steps x 6 inputs).
void BM_NormalStream(benchmark::State& state) {
  std::vector<float> out(66 * 6);
  std::uint64_t rollout = 0;
  for (auto _ : state) {
    NormalStream(StreamKey{0, 0, 0, rollout++}).fill(out.data(), out.size());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["time/draw"] = benchmark::Counter(
      static_cast<double>(state.iterations() * out.size()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_NormalStream);

void grid(benchmark::internal::Benchmark* b) {
  for (int threads : {1, 2}) {
    for (int k : {100, 1000, 10000}) b->Args({k, threads});
  }
  b->ArgNames({"K", "threads"})->UseRealTime()->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_DoubleIntegrator)->Apply(grid);
BENCHMARK(BM_Pendulum)->Apply(grid);
BENCHMARK(BM_PendulumOnce)
    ->Apply([](benchmark::internal::Benchmark* b) {
      for (int batch : {0, 1}) {
        for (int threads : {1, 2}) {
          for (int k : {100, 1000, 10000}) b->Args({k, threads, batch});
        }
      }
      b->ArgNames({"K", "threads", "batch"})->UseRealTime()->Unit(benchmark::kMicrosecond);
    });
BENCHMARK(BM_Overhead6D)->Args({1000, 1})->Args({10000, 1})->ArgNames({"K", "threads"})
    ->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
