// A pool's speed-up measured with the host's drift taken out: the same work on 1 thread pinned
// to each CPU in turn and on n threads, in alternating segments inside one Google Benchmark.
//
// On a shared virtual machine one CPU can run 20-30 % slower than another for seconds to
// minutes, so a threads:1 and a threads:2 benchmark run one after the other can see different
// machines, and an unpinned 1-thread time depends on which CPU it landed on. Here every round
// (one benchmark iteration) times the 1-thread work pinned to each of the process's CPUs, then
// the n-thread work unpinned, each a segment of `warm` untimed and `timed` timed calls, so that
// the whole round sees the machine in one state. Linux only (it pins threads).
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <string>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

namespace amppi::benchmarks {

/// How run_interleaved times: calls per segment before the timing starts (the data moving to
/// the CPU's caches after a migration), timed calls per segment, and the counters' unit.
struct Segments {
  int warm = 2;
  int timed = 10;
  benchmark::TimeUnit unit = benchmark::kMicrosecond;
};

/// Runs the benchmark's rounds: each calls `one()` (the work on 1 thread) in a segment on each
/// CPU of the calling thread's affinity, pinned there, and `many()` (the same work on `threads`
/// threads) in a segment unpinned. Sets the counters: the medians over the rounds of each
/// segment's time per call (in segments.unit), "1 thread CPU c [unit]" and "<threads> threads
/// [unit]", and from them "speed-up over the fastest CPU" (the fastest CPU's median over the
/// n-thread one: the most conservative reading) and "the CPUs' bound" (the fastest `threads`
/// CPUs' rates added, in units of the fastest's: what the CPUs allowed). The rounds interleave
/// the segments, so that all the medians come from the same spell of the machine; a ratio per
/// round would take the lower of two noisy 1-thread segments and read low (the paper's update:
/// 1.78x per round where the medians' ratio read 1.83x). Skips with an error on fewer than 2
/// CPUs, where the affinity cannot be set, for segments of no timed call, and off Linux.
template <class One, class Many>
void run_interleaved(benchmark::State& state, int threads, One&& one, Many&& many,
                     Segments segments = {}) {
#if defined(__linux__)
  if (segments.warm < 0 || segments.timed < 1) {
    state.SkipWithError("run_interleaved: warm should be at least 0 and timed at least 1");
    return;
  }
  const double unit = benchmark::GetTimeUnitMultiplier(segments.unit);
  const std::string suffix = std::string(" [") + benchmark::GetTimeUnitString(segments.unit) + "]";
  const auto segment = [&](auto& work) {
    for (int i = 0; i < segments.warm; ++i) work();
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < segments.timed; ++i) work();
    return unit * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() /
           segments.timed;
  };
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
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
  std::vector<std::vector<double>> single(cpus.size());
  std::vector<double> multi;
  for (auto _ : state) {
    bool pinned = true;
    for (std::size_t i = 0; i < cpus.size() && pinned; ++i) {
      cpu_set_t only;
      CPU_ZERO(&only);
      CPU_SET(cpus[i], &only);
      pinned = pthread_setaffinity_np(pthread_self(), sizeof only, &only) == 0;
      if (pinned) single[i].push_back(segment(one));
    }
    if (pthread_setaffinity_np(pthread_self(), sizeof all, &all) != 0 || !pinned) {
      state.SkipWithError("pthread_setaffinity_np failed");
      break;
    }
    multi.push_back(segment(many));
  }
  if (multi.empty()) return;
  std::vector<double> times;  // each CPU's median 1-thread time
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    times.push_back(median(single[i]));
    state.counters["1 thread CPU " + std::to_string(cpus[i]) + suffix] = times.back();
  }
  std::sort(times.begin(), times.end());
  double rates = 0.0;
  for (std::size_t i = 0; i < times.size() && i < static_cast<std::size_t>(threads); ++i) {
    rates += times.front() / times[i];
  }
  state.counters[std::to_string(threads) + " threads" + suffix] = median(multi);
  state.counters["speed-up over the fastest CPU"] = times.front() / median(multi);
  state.counters["the CPUs' bound"] = rates;
#else
  (void)threads;
  (void)one;
  (void)many;
  (void)segments;
  state.SkipWithError("pins threads to CPUs: Linux only");
#endif
}

}  // namespace amppi::benchmarks
