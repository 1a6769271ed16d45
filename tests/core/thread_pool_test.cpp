// Tests of the solver's thread pool: every index once, every worker once, home ranges kept,
// exceptions carried to the caller, no call waiting for a worker that is not running, and a
// started chunk of a worker that stops run again by another (backups), the workers named.
#include "amppi/core/thread_pool.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <string>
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

#if defined(__linux__)
// Each worker thread carries its name, so `ps -L` and `top -H` tell them from the rest.
TEST(ThreadPool, NamesItsWorkerThreads) {
  ThreadPool pool(3);
  std::vector<std::string> names(3);
  pool.for_each_worker([&](int w) {
    std::array<char, 16> name{};
    ASSERT_EQ(pthread_getname_np(pthread_self(), name.data(), name.size()), 0);
    names[static_cast<std::size_t>(w)] = name.data();
  });
  EXPECT_EQ(names[1], "amppi-worker-1");
  EXPECT_EQ(names[2], "amppi-worker-2");
  EXPECT_EQ(names[0].rfind("amppi-worker", 0), std::string::npos);  // the caller's own
}
#endif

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

// A BackupTask that counts what the pool did: chunk c's result is c * c, computed into the
// worker's own slot and committed into `out`.
struct CountingTask {
  struct Shared {
    explicit Shared(std::size_t chunks, int workers)
        : out(chunks, 0), commits(chunks), runs(chunks), slot(static_cast<std::size_t>(workers)) {}
    std::vector<std::size_t> out;
    std::vector<std::atomic<int>> commits;
    std::vector<std::atomic<int>> runs;
    std::vector<std::size_t> slot;  // each worker's own result of its last chunk
    std::atomic<bool> bad_worker{false};
  };
  Shared* shared;
  void prepare(int w, std::size_t) const {
    if (w < 0 || static_cast<std::size_t>(w) >= shared->slot.size()) shared->bad_worker = true;
  }
  void run(int w, std::size_t c, const ChunkRun&) const {
    shared->runs[c]++;
    shared->slot[static_cast<std::size_t>(w)] = c * c;
  }
  void commit(int w, std::size_t c) const {
    shared->commits[c]++;
    shared->out[c] = shared->slot[static_cast<std::size_t>(w)];
  }
};

TEST(ThreadPool, CommitsEveryChunkOfABackupCallOnce) {
  for (int workers : {1, 2, 7}) {
    ThreadPool pool(workers);
    for (std::size_t chunks : {0u, 1u, 5u, 1000u}) {
      for (int call = 0; call < 3; ++call) {
        CountingTask::Shared shared(chunks, workers);
        pool.parallel_for_with_backups(chunks, CountingTask{&shared});
        pool.wait_idle();
        for (std::size_t c = 0; c < chunks; ++c) {
          EXPECT_EQ(shared.commits[c].load(), 1) << c;
          EXPECT_GE(shared.runs[c].load(), 1) << c;
          EXPECT_EQ(shared.out[c], c * c) << c;
        }
        EXPECT_FALSE(shared.bad_worker.load());
      }
    }
  }
}

TEST(ThreadPool, RethrowsABackupTasksException) {
  struct Throwing {
    std::atomic<int>* commits;
    void prepare(int, std::size_t) const {}
    void run(int, std::size_t c, const ChunkRun&) const {
      if (c == 7) throw std::runtime_error("boom");
    }
    void commit(int, std::size_t) const { commits->fetch_add(1); }
  };
  ThreadPool pool(3);
  std::atomic<int> commits{0};
  EXPECT_THROW(pool.parallel_for_with_backups(64, Throwing{&commits}), std::runtime_error);
  EXPECT_LT(commits.load(), 64);  // chunk 7 is never committed
  pool.wait_idle();
  CountingTask::Shared shared(64, 3);
  pool.parallel_for_with_backups(64, CountingTask{&shared});
  for (std::size_t c = 0; c < 64; ++c) EXPECT_EQ(shared.commits[c].load(), 1) << c;
}

// The last worker stops inside the first chunk it starts until the call has returned, blocked
// (as a descheduled thread: it gets no CPU time, which is how the pool tells one from a slow
// run): the caller must run that chunk again as a backup and commit it, and the stopped run,
// let go, must see that it was superseded and have its result dropped. Without backups the call
// would wait for the stopped worker, which waits for the call: the 60 s way out then fails it.
// With 3 workers the other one keeps going meanwhile. (A stopper that spun on sched_yield
// instead got CPU time or not depending on where the kernel placed the threads.)
TEST(ThreadPool, ABackupFinishesTheChunkOfAWorkerThatStopped) {
  constexpr std::size_t chunks = 8;
  struct Shared {
    std::atomic<int> stopped_chunk{-1};  // -1 until the stopper stops in a chunk
    std::atomic<bool> returned{false};   // set once the call has returned, under `release`
    std::mutex release;
    std::condition_variable released;
    std::atomic<bool> saw_superseded{false};
    std::atomic<bool> gave_up{false};
    std::vector<int> committed_by = std::vector<int>(chunks, -1);
    std::vector<std::atomic<int>> commits = std::vector<std::atomic<int>>(chunks);
  };
  struct Stopping {
    int stopper;  // the worker that stops
    Shared* shared;
    void prepare(int, std::size_t) const {}
    void run(int w, std::size_t c, const ChunkRun& run) const {
      if (w != stopper && !run.backup()) {
        // The other workers' chunks wait until the stopper holds one (or is clearly not
        // coming), so that they cannot take all the chunks before it starts.
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (shared->stopped_chunk.load() < 0 && std::chrono::steady_clock::now() < until) {
          std::this_thread::yield();
        }
        return;
      }
      int none = -1;
      if (w == stopper &&
          shared->stopped_chunk.compare_exchange_strong(none, static_cast<int>(c))) {
        std::unique_lock lock(shared->release);
        if (!shared->released.wait_for(lock, std::chrono::seconds(60),
                                       [&] { return shared->returned.load(); })) {
          shared->gave_up.store(true);
        }
        shared->saw_superseded.store(run.superseded());
      }
    }
    void commit(int w, std::size_t c) const {
      shared->commits[c]++;
      shared->committed_by[c] = w;
    }
  };
  for (int workers : {2, 3}) {
    SCOPED_TRACE(std::to_string(workers) + " workers");
    ThreadPool pool(workers);
    Shared shared;
    pool.parallel_for_with_backups(chunks, Stopping{workers - 1, &shared});
    {
      std::lock_guard lock(shared.release);
      shared.returned.store(true);
    }
    shared.released.notify_all();
    pool.wait_idle();
    EXPECT_FALSE(shared.gave_up.load()) << "the call waited for the stopped worker";
    if (shared.stopped_chunk.load() < 0) {
      GTEST_SKIP() << "the worker did not start a chunk within 10 s";
    }
    const auto stopped = static_cast<std::size_t>(shared.stopped_chunk.load());
    EXPECT_EQ(shared.committed_by[stopped], 0) << "the stopped chunk was not backed up";
    EXPECT_TRUE(shared.saw_superseded.load());
    for (std::size_t c = 0; c < chunks; ++c) EXPECT_EQ(shared.commits[c].load(), 1) << c;
    // The pool goes on as before, the stopped worker included.
    CountingTask::Shared counting(1000, workers);
    pool.parallel_for_with_backups(1000, CountingTask{&counting});
    for (std::size_t c = 0; c < 1000; ++c) EXPECT_EQ(counting.commits[c].load(), 1) << c;
  }
}

TEST(ThreadPool, RejectsZeroWorkers) { EXPECT_THROW(ThreadPool(0), std::invalid_argument); }

}  // namespace
}  // namespace amppi
