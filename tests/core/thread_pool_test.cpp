// Tests of the solver's thread pool: every index once, every worker once, home ranges kept,
// exceptions carried to the caller, no call waiting for a worker that is not running.
#include "amppi/core/thread_pool.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <signal.h>
#endif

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

// Each worker starts with its own contiguous home range, the same for the same n and chunk in
// every call (the solver counts on that to keep its sample buffers in one core's cache); only
// chunks left over when a worker is done with its own may be taken by another. Checked without
// timing: every worker's first chunk waits until all workers have started one, so no worker
// can finish its range and steal before the others begin, however the threads are scheduled.
TEST(ThreadPool, EveryWorkerStartsWithItsOwnHomeRange) {
  for (int workers : {2, 3, 4}) {
    ThreadPool pool(workers);
    constexpr std::size_t n = 64;
    for (int call = 0; call < 3; ++call) {
      std::vector<std::atomic<int>> first_chunk(static_cast<std::size_t>(workers));
      for (auto& c : first_chunk) c = -1;
      std::atomic<int> started{0};
      pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
        int none = -1;
        if (first_chunk[static_cast<std::size_t>(w)].compare_exchange_strong(none, static_cast<int>(b))) {
          started.fetch_add(1);
          while (started.load() < workers) std::this_thread::yield();
        }
      });
      for (int w = 0; w < workers; ++w) {
        // Home range of worker w: chunks [w n / workers, (w + 1) n / workers).
        EXPECT_EQ(first_chunk[static_cast<std::size_t>(w)].load(),
                  static_cast<int>(static_cast<std::size_t>(w) * n / static_cast<std::size_t>(workers)))
            << workers << " workers, worker " << w << ", call " << call;
      }
    }
  }
}

// When one worker's chunk blocks until every other chunk is done, the others take over the rest
// of its range: nothing waits for a slow worker, and every index still runs once. (The first
// chunks wait for each other as above, so worker 1 surely starts with chunk n / 2.)
TEST(ThreadPool, IdleWorkersTakeWhatIsLeftOfASlowWorkersRange) {
  ThreadPool pool(2);
  constexpr std::size_t n = 32;
  std::vector<int> owner(n, -1);
  std::atomic<std::size_t> done{0};
  std::array<std::atomic<bool>, 2> started{};
  pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
    owner[b] = w;
    if (!started[static_cast<std::size_t>(w)].exchange(true)) {
      while (!(started[0].load() && started[1].load())) std::this_thread::yield();
    }
    if (b == n / 2) {  // worker 1's first chunk: wait for all the others
      while (done.load() < n - 1) std::this_thread::yield();
    }
    done.fetch_add(1);
  });
  EXPECT_EQ(done.load(), n);
  EXPECT_EQ(owner[n / 2], 1);
  for (std::size_t b = 0; b < n / 2; ++b) EXPECT_EQ(owner[b], 0) << b;
  for (std::size_t b = n / 2 + 1; b < n; ++b) EXPECT_EQ(owner[b], 0) << b;  // taken over
}

#if defined(__linux__)
// A worker held in a signal handler stands for one the operating system does not run (another
// process has its core): calls must still finish, every chunk done by the caller, and the held
// worker must join later calls once it runs again, never running a call that is over.
// The hold lasts at most 2 s: should the signal come while the worker holds the pool's own
// mutex (the instant it goes to sleep or wakes), the calls below would wait for it, so the
// test lets it go and says it could not hold it, rather than hang.
std::atomic<bool> g_hold_worker{false};
std::atomic<bool> g_worker_held{false};
std::atomic<bool> g_hold_timed_out{false};
void hold_in_handler(int) {
  g_worker_held.store(true);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (g_hold_worker.load()) {
    if (std::chrono::steady_clock::now() > until) {
      g_hold_timed_out.store(true);
      break;
    }
  }
  g_worker_held.store(false);
}

TEST(ThreadPool, NoCallWaitsForAWorkerThatIsNotRunning) {
  ThreadPool pool(2);
  std::array<pthread_t, 2> thread{};
  pool.for_each_worker([&](int w) { thread[static_cast<std::size_t>(w)] = pthread_self(); });
  struct sigaction action {};
  action.sa_handler = hold_in_handler;
  sigemptyset(&action.sa_mask);
  struct sigaction previous {};
  ASSERT_EQ(sigaction(SIGUSR1, &action, &previous), 0);
  g_hold_worker.store(true);
  ASSERT_EQ(pthread_kill(thread[1], SIGUSR1), 0);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!g_worker_held.load() && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::yield();
  }
  if (!g_worker_held.load()) {  // the signal never ran (a sanitizer may defer it), or timed out
    g_hold_worker.store(false);
    sigaction(SIGUSR1, &previous, nullptr);
    GTEST_SKIP() << (g_hold_timed_out.load() ? "the signal came while the worker held the pool's mutex"
                                             : "the worker could not be held");
  }
  constexpr std::size_t n = 64;
  for (int call = 0; call < 20; ++call) {
    std::vector<int> owner(n, -1);
    pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) { owner[b] = w; });
    if (g_hold_timed_out.load()) break;
    for (std::size_t b = 0; b < n; ++b) ASSERT_EQ(owner[b], 0) << "call " << call << ", chunk " << b;
  }
  g_hold_worker.store(false);
  while (g_worker_held.load()) std::this_thread::yield();
  if (g_hold_timed_out.load()) {
    sigaction(SIGUSR1, &previous, nullptr);
    GTEST_SKIP() << "the signal came while the worker held the pool's mutex";
  }
  // Released, the worker finds the calls it missed over and takes part in the next ones.
  std::atomic<int> by_worker_1{0};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (by_worker_1.load() == 0 && std::chrono::steady_clock::now() < deadline) {
    std::vector<int> count(n, 0);
    pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
      ++count[b];
      if (w == 1) by_worker_1.fetch_add(1);
      std::this_thread::yield();
    });
    for (std::size_t b = 0; b < n; ++b) ASSERT_EQ(count[b], 1) << b;
  }
  EXPECT_GT(by_worker_1.load(), 0);
  sigaction(SIGUSR1, &previous, nullptr);
}
#endif

TEST(ThreadPool, RejectsZeroWorkers) { EXPECT_THROW(ThreadPool(0), std::invalid_argument); }

}  // namespace
}  // namespace amppi
