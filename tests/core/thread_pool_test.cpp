// Tests of the solver's thread pool: every index once, every worker once, home ranges kept,
// exceptions carried to the caller, no call waiting for a worker that is not running, and a
// started chunk of a worker that stops run again by another (backups), the workers named.
#include "amppi/core/thread_pool.hpp"

#include <gtest/gtest.h>

#include <algorithm>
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
#include <sys/syscall.h>
#include <unistd.h>

#include <fstream>
#endif

namespace amppi {
namespace {

/// Polls `done` (yielding between polls) for up to 30 s; whether it became true. A chunk that
/// waits for other workers with it fails its test, instead of hanging, if one never runs.
template <class Done>
bool yield_until(Done&& done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::yield();
  }
  return true;
}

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
      std::atomic<bool> timed_out{false};
      pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
        int none = -1;
        if (first_chunk[static_cast<std::size_t>(w)].compare_exchange_strong(none, static_cast<int>(b))) {
          started.fetch_add(1);
          if (!yield_until([&] { return started.load() >= workers; })) timed_out = true;
        }
      });
      EXPECT_FALSE(timed_out.load()) << workers << " workers: not every worker started within 30 s";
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
  std::atomic<bool> timed_out{false};
  pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
    owner[b] = w;
    if (!started[static_cast<std::size_t>(w)].exchange(true) &&
        !yield_until([&] { return started[0].load() && started[1].load(); })) {
      timed_out = true;
    }
    if (b == n / 2 && !yield_until([&] { return done.load() >= n - 1; })) {
      timed_out = true;  // worker 1's first chunk: wait for all the others
    }
    done.fetch_add(1);
  });
  ASSERT_FALSE(timed_out.load()) << "a worker waited 30 s for the other to start or finish";
  EXPECT_EQ(done.load(), n);
  EXPECT_EQ(owner[n / 2], 1);
  for (std::size_t b = 0; b < n / 2; ++b) EXPECT_EQ(owner[b], 0) << b;
  for (std::size_t b = n / 2 + 1; b < n; ++b) EXPECT_EQ(owner[b], 0) << b;  // taken over
}

#if defined(__linux__)
// A worker held in a signal handler stands for one the operating system does not run (another
// process has its core): calls must still finish, every chunk done by the caller, and the held
// worker must join later calls once it runs again. The signal is sent only once the worker is
// asleep waiting for a call (its thread's state 'S'): it then holds none of the pool's locks,
// so anything that keeps the calls waiting is the pool waiting for the held worker, which the
// watchdog reports as a failure after letting the worker go (rather than hang).
std::atomic<bool> g_hold_worker{false};
std::atomic<bool> g_worker_held{false};
void hold_in_handler(int) {
  g_worker_held.store(true);
  while (g_hold_worker.load()) {
  }
  g_worker_held.store(false);
}

/// The scheduler's state of thread `tid` of this process ('R' running, 'S' asleep in a system
/// call, ...; '?' if unreadable), from /proc/self/task/<tid>/stat.
char thread_state(pid_t tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/stat");
  std::string stat;
  std::getline(in, stat);
  const std::size_t name_end = stat.rfind(')');  // the name may hold spaces and parentheses
  return name_end == std::string::npos || name_end + 2 >= stat.size() ? '?' : stat[name_end + 2];
}

TEST(ThreadPool, NoCallWaitsForAWorkerThatIsNotRunning) {
  using namespace std::chrono_literals;
  ThreadPool pool(2);
  std::array<pthread_t, 2> thread{};
  std::array<pid_t, 2> tid{};
  pool.for_each_worker([&](int w) {
    thread[static_cast<std::size_t>(w)] = pthread_self();
    tid[static_cast<std::size_t>(w)] = static_cast<pid_t>(syscall(SYS_gettid));
  });
  // An idle worker polls for about a millisecond, then sleeps until the next call.
  const auto asleep_by = std::chrono::steady_clock::now() + 30s;
  while (thread_state(tid[1]) != 'S' && std::chrono::steady_clock::now() < asleep_by) {
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(thread_state(tid[1]), 'S') << "the idle worker did not go to sleep within 30 s";
  struct sigaction action {};
  action.sa_handler = hold_in_handler;
  sigemptyset(&action.sa_mask);
  struct sigaction previous {};
  ASSERT_EQ(sigaction(SIGUSR1, &action, &previous), 0);
  g_hold_worker.store(true);
  ASSERT_EQ(pthread_kill(thread[1], SIGUSR1), 0);
  const auto held_by = std::chrono::steady_clock::now() + 30s;
  while (!g_worker_held.load() && std::chrono::steady_clock::now() < held_by) {
    std::this_thread::sleep_for(1ms);
  }
  if (!g_worker_held.load()) {  // nothing the pool did: the signal itself never ran
    g_hold_worker.store(false);
    sigaction(SIGUSR1, &previous, nullptr);
    GTEST_SKIP() << "the signal to hold the worker was not delivered within 30 s";
  }
  // The calls, each of which takes microseconds, under a watchdog that lets the worker go if
  // they have not all returned after 20 s (so that a call waiting for it ends, and fails).
  constexpr std::size_t n = 64;
  constexpr int calls = 20;
  std::mutex watch;
  std::condition_variable watch_wake;
  bool calls_done = false;
  bool released_by_watchdog = false;
  std::thread watchdog([&] {
    std::unique_lock lock(watch);
    if (!watch_wake.wait_for(lock, 20s, [&] { return calls_done; })) {
      released_by_watchdog = true;
      g_hold_worker.store(false);
    }
  });
  std::vector<std::vector<int>> owners(calls, std::vector<int>(n, -1));
  for (auto& owner : owners) {
    pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) { owner[b] = w; });
  }
  {
    std::lock_guard lock(watch);
    calls_done = true;
  }
  watch_wake.notify_one();
  watchdog.join();
  g_hold_worker.store(false);
  while (g_worker_held.load()) std::this_thread::yield();
  sigaction(SIGUSR1, &previous, nullptr);
  EXPECT_FALSE(released_by_watchdog)
      << "parallel_for waited for worker 1, which was not running: " << calls
      << " calls had not returned after 20 s";
  for (int call = 0; call < calls; ++call) {
    const auto& owner = owners[static_cast<std::size_t>(call)];
    const auto by_caller = std::count(owner.begin(), owner.end(), 0);
    EXPECT_EQ(by_caller, static_cast<std::ptrdiff_t>(n))
        << "call " << call << ": only " << by_caller << " of " << n
        << " chunks done by the caller while worker 1 was held";
  }
  // Released, the worker finds the calls it missed over and takes part in the next one: the
  // caller's first chunk waits for it to run one of its own (30 s at most), so the caller
  // cannot do them all first.
  std::mutex m;
  std::condition_variable worker_ran;
  bool by_worker_1 = false;
  std::vector<int> count(n, 0);
  pool.parallel_for(n, 1, [&](int w, std::size_t b, std::size_t) {
    ++count[b];
    std::unique_lock lock(m);
    if (w == 1) {
      by_worker_1 = true;
      worker_ran.notify_all();
    } else if (b == 0) {
      worker_ran.wait_for(lock, 30s, [&] { return by_worker_1; });
    }
  });
  EXPECT_TRUE(by_worker_1) << "the released worker took no part in the next call within 30 s";
  for (std::size_t b = 0; b < n; ++b) EXPECT_EQ(count[b], 1) << b;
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
  pool.wait_idle();  // before `shared` goes, which a run a backup beat may still write
  for (std::size_t c = 0; c < 64; ++c) EXPECT_EQ(shared.commits[c].load(), 1) << c;
}

// The last worker stops inside the first chunk it starts until the call has returned, blocked
// (as a descheduled thread: it gets no CPU time, which is how the pool tells one from a slow
// run): the caller must run that chunk again as a backup and commit it, and the stopped run,
// let go, must see that it was superseded and have its result dropped. Without backups the call
// would wait for the stopped worker, which waits for the call: the 60 s way out then fails it.
// With 3 workers the other one keeps going meanwhile. (A stopper that spun on sched_yield
// instead got CPU time or not depending on where the kernel placed the threads.) The other
// workers' first chunks wait until the stopper holds one of its own, so they cannot take them
// all before it starts; a stopper that starts none within 30 s fails the round.
TEST(ThreadPool, ABackupFinishesTheChunkOfAWorkerThatStopped) {
  using namespace std::chrono_literals;
  constexpr std::size_t chunks = 8;
  struct Shared {
    std::atomic<int> stopped_chunk{-1};  // -1 until the stopper stops in a chunk
    std::atomic<bool> returned{false};   // set once the call has returned, under `release`
    std::mutex release;
    std::condition_variable stopper_started;
    std::condition_variable released;
    bool stopper_missing = false;  // under `release`: the others stopped waiting for it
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
        std::unique_lock lock(shared->release);
        if (!shared->stopper_started.wait_for(lock, 30s, [&] {
              return shared->stopped_chunk.load() >= 0 || shared->stopper_missing;
            })) {
          shared->stopper_missing = true;
        }
        return;
      }
      int none = -1;
      if (w == stopper &&
          shared->stopped_chunk.compare_exchange_strong(none, static_cast<int>(c))) {
        std::unique_lock lock(shared->release);
        shared->stopper_started.notify_all();
        if (!shared->released.wait_for(lock, 60s, [&] { return shared->returned.load(); })) {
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
    for (std::size_t c = 0; c < chunks; ++c) EXPECT_EQ(shared.commits[c].load(), 1) << c;
    if (shared.stopped_chunk.load() < 0) {
      ADD_FAILURE() << "worker " << workers - 1 << " started no chunk of its own within 30 s";
    } else {
      const auto stopped = static_cast<std::size_t>(shared.stopped_chunk.load());
      EXPECT_EQ(shared.committed_by[stopped], 0) << "the stopped chunk was not backed up";
      EXPECT_TRUE(shared.saw_superseded.load());
    }
    // The pool goes on as before, the stopped worker included.
    CountingTask::Shared counting(1000, workers);
    pool.parallel_for_with_backups(1000, CountingTask{&counting});
    pool.wait_idle();  // a run a backup beat may still write its slot in `counting`
    for (std::size_t c = 0; c < 1000; ++c) EXPECT_EQ(counting.commits[c].load(), 1) << c;
  }
}

TEST(ThreadPool, RejectsZeroWorkers) { EXPECT_THROW(ThreadPool(0), std::invalid_argument); }

}  // namespace
}  // namespace amppi
