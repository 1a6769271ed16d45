// Rollouts and sample-steps per second of amppi::Solver against K and threads, the solver's own
// overhead per sample-step (a model whose step does nothing, 6-D input), and the pool's
// speed-up measured with the host's drift taken out (BM_PendulumInterleaved).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <string>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

#include "amppi/core/solver.hpp"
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

#if defined(__linux__)
/// Restricts the calling thread to the CPUs in `cpus`; whether it could.
bool pin_to(const cpu_set_t& cpus) {
  return pthread_setaffinity_np(pthread_self(), sizeof cpus, &cpus) == 0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
#endif

/// The pool's speed-up of `threads` threads over 1 on the pendulum, with the host's drift taken
/// out. On a shared virtual machine one CPU can run 20-30 % slower than another for seconds to
/// minutes, so two benchmarks run one after the other (BM_Pendulum at threads:1, then threads:2)
/// can see different machines, and an unpinned 1-thread time depends on which CPU it landed on.
/// Here every round times a 1-thread solver pinned to each of the process's CPUs in turn, then
/// the `threads`-thread solver unpinned, each a segment of kWarm untimed and kTimed timed updates
/// (a few ms at K = 1000), so that all of a round sees the machine in one state. Counters,
/// medians over the rounds: each CPU's 1-thread time, the `threads`-thread time, the speed-up
/// over the fastest CPU of the round (the most conservative reading), and the best speed-up the
/// round's CPUs allowed (the fastest `threads` CPUs' rates added; cpu_speeds.py's bound).
/// Linux only (it pins threads); skipped with one CPU.
void BM_PendulumInterleaved(benchmark::State& state) {
#if defined(__linux__)
  constexpr int kWarm = 2, kTimed = 10;
  cpu_set_t all;
  CPU_ZERO(&all);
  if (pthread_getaffinity_np(pthread_self(), sizeof all, &all) != 0) {
    state.SkipWithError("pthread_getaffinity_np failed");
    return;
  }
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &all)) cpus.push_back(c);
  }
  if (cpus.size() < 2) {
    state.SkipWithError("needs at least 2 CPUs");
    return;
  }
  SolverConfig cfg = base_config(1, 0.05, 15);
  cfg.rollouts = static_cast<int>(state.range(0));
  cfg.threads = 1;
  Solver<Pendulum, SwingUpCost> one(Pendulum{}, SwingUpCost{}, cfg);
  cfg.threads = static_cast<int>(state.range(1));
  Solver<Pendulum, SwingUpCost> many(Pendulum{}, SwingUpCost{}, cfg);
  const Eigen::Vector2d x0(3.14, 0.0);
  double t = 0.0;
  // Microseconds per update of kTimed updates after kWarm (the data moving to this CPU's cache).
  const auto segment = [&](Solver<Pendulum, SwingUpCost>& solver) {
    for (int i = 0; i < kWarm; ++i, t += cfg.dt) solver.update(x0, t);
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < kTimed; ++i, t += cfg.dt) solver.update(x0, t);
    benchmark::DoNotOptimize(solver.inputs().data());
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
               .count() / kTimed;
  };
  std::vector<std::vector<double>> single(cpus.size());
  std::vector<double> multi, speedup, bound;
  for (auto _ : state) {
    for (std::size_t i = 0; i < cpus.size(); ++i) {
      cpu_set_t only;
      CPU_ZERO(&only);
      CPU_SET(cpus[i], &only);
      if (!pin_to(only)) break;
      single[i].push_back(segment(one));
    }
    if (!pin_to(all) || single.back().size() != multi.size() + 1) {
      state.SkipWithError("pthread_setaffinity_np failed");
      break;
    }
    multi.push_back(segment(many));
    std::vector<double> times;
    for (const auto& cpu : single) times.push_back(cpu.back());
    std::sort(times.begin(), times.end());
    // The fastest `threads` CPUs' rates added, in units of the fastest CPU's.
    double rates = 0.0;
    for (std::size_t i = 0; i < times.size() && i < static_cast<std::size_t>(cfg.threads); ++i) {
      rates += times.front() / times[i];
    }
    speedup.push_back(times.front() / multi.back());
    bound.push_back(rates);
  }
  if (multi.empty()) return;
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    state.counters["1 thread CPU " + std::to_string(cpus[i]) + " [us]"] = median(single[i]);
  }
  state.counters[std::to_string(cfg.threads) + " threads [us]"] = median(multi);
  state.counters["speed-up over the fastest CPU"] = median(speedup);
  state.counters["the CPUs' bound"] = median(bound);
#else
  state.SkipWithError("pins threads to CPUs: Linux only");
#endif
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
