// Tests of the solver's thread pool: every index once, every worker once, home ranges kept,
// exceptions carried to the caller.
#include "amppi/core/thread_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace amppi {
namespace {

TEST(ThreadPool, VisitsEveryIndexOnceWithValidWorkerIds) {
  for (int workers : {1, 2, 7}) {
    ThreadPool pool(workers);
    for (std::size_t n : {0u, 1u, 5u, 1000u}) {
      std::vector<std::atomic<int>> hits(n);
      std::atomic<bool> bad_worker{false};
      pool.parallel_for(n, 3, [&](int w, std::size_t b, std::size_t e) {
        if (w < 0 || w >= workers) bad_worker = true;
        for (std::size_t i = b; i < e; ++i) hits[i]++;
      });
      for (auto& h : hits) EXPECT_EQ(h.load(), 1);
      EXPECT_FALSE(bad_worker.load());
    }
  }
}

TEST(ThreadPool, RethrowsTheWorkersException) {
  ThreadPool pool(3);
  EXPECT_THROW(pool.parallel_for(100, 1,
                                 [](int, std::size_t b, std::size_t) {
                                   if (b == 57) throw std::runtime_error("boom");
                                 }),
               std::runtime_error);
  // The pool still works afterwards.
  std::atomic<int> count{0};
  pool.parallel_for(10, 1, [&](int, std::size_t, std::size_t) { count++; });
  EXPECT_EQ(count.load(), 10);
}

TEST(ThreadPool, ForEachWorkerRunsOnceOnEveryWorker) {
  for (int workers : {1, 2, 7}) {
    ThreadPool pool(workers);
    for (int round = 0; round < 20; ++round) {
      std::vector<std::atomic<int>> calls(static_cast<std::size_t>(workers));
      pool.for_each_worker([&](int w) {
        ASSERT_GE(w, 0);
        ASSERT_LT(w, workers);
        calls[static_cast<std::size_t>(w)]++;
      });
      for (auto& c : calls) EXPECT_EQ(c.load(), 1);
    }
  }
}

TEST(ThreadPool, ForEachWorkerRethrows) {
  ThreadPool pool(2);
  EXPECT_THROW(pool.for_each_worker([](int w) {
    if (w == 1) throw std::runtime_error("boom");
  }),
               std::runtime_error);
  std::atomic<int> count{0};
  pool.for_each_worker([&](int) { count++; });
  EXPECT_EQ(count.load(), 2);
}

// Chunks of equal cost: each worker does its own contiguous home range, whoever else finishes
// first, so most chunks stay with the same worker from one call to the next (the solver counts
// on that to keep its sample buffers in one core's cache). Only stolen chunks may move.
TEST(ThreadPool, KeepsMostChunksOnTheirHomeWorker) {
  ThreadPool pool(2);
  constexpr std::size_t n = 64;
  std::vector<int> first(n, -1), second(n, -1);
  const auto record = [&](std::vector<int>& owner) {
    pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
      owner[b] = w;
      volatile double x = 1.0;  // ~1 us of work per chunk
      for (int i = 0; i < 300; ++i) x = x * 1.0000001;
    });
  };
  record(first);
  record(second);
  int same = 0;
  for (std::size_t i = 0; i < n; ++i) same += first[i] == second[i] ? 1 : 0;
  EXPECT_GE(same, static_cast<int>(n) / 2);
}

TEST(ThreadPool, RejectsZeroWorkers) { EXPECT_THROW(ThreadPool(0), std::invalid_argument); }

}  // namespace
}  // namespace amppi
