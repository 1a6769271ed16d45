// A small fork-join thread pool owned by one solver: parallel_for over an index range, with the
// calling thread working as worker 0. Results never depend on which worker ran an index.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <cstddef>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace amppi {

/// Fork-join pool with a fixed number of workers (the caller counts as one of them).
///
/// `parallel_for(n, chunk, fn)` calls `fn(worker, begin, end)` on disjoint chunks covering
/// [0, n) and returns when all are done; `for_each_worker(fn)` calls `fn(worker)` once on every
/// worker, for work that must run on each thread (setting its scheduling priority, say).
///
/// Scheduling: the chunks are split into one contiguous home range per worker; a worker runs its
/// own range first, then takes what is left of the others' (so a slow rollout does not stall the
/// rest). The same n and chunk give each worker the same home range every call, so data a worker
/// wrote for chunk c in one call is still in its cache when it handles c again (an index handed
/// to whichever worker is free would move every sample buffer between cores each iteration).
/// `worker` in [0, size()) indexes per-worker scratch.
///
/// No parallel_for waits for a particular worker: it returns when every chunk is done, whoever
/// did them. A worker the operating system has not run yet (descheduled by another process, or
/// still waking up) finds its range taken by the others and joins a later call; only a chunk
/// already started is waited for. So with one core taken by another program, two workers are
/// never much slower than one. Workers poll for up to a millisecond before sleeping (yielding
/// the core to any other runnable thread after the first ~20 us), which keeps the fork latency
/// at a few microseconds between the solver's phases without burning a core while the solver
/// is idle; the caller's join spins ~20 us, then blocks. One call at a time: the pool is not
/// meant to be shared between callers.
class ThreadPool {
 public:
  /// Starts workers - 1 threads. Throws std::invalid_argument if `workers` < 1.
  explicit ThreadPool(int workers) : workers_(workers) {
    if (workers < 1) {
      throw std::invalid_argument("amppi::ThreadPool: workers = " + std::to_string(workers) +
                                  " (it should be at least 1)");
    }
    ranges_ = std::vector<HomeRange>(static_cast<std::size_t>(workers));
    threads_.reserve(static_cast<std::size_t>(workers - 1));
    for (int w = 1; w < workers; ++w) {
      threads_.emplace_back([this, w] { worker_loop(w); });
    }
  }

  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  ~ThreadPool() {
    {
      std::lock_guard lock(mutex_);
      stopping_.store(true, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }

  /// Number of workers, the calling thread included.
  [[nodiscard]] int size() const noexcept { return workers_; }

  /// Runs fn(worker, begin, end) over [0, n) in chunks of `chunk` indices (the last may be
  /// shorter). Exceptions thrown by fn are rethrown here (the first one) after the chunks already
  /// started have finished; chunks not started by then are not run. Throws std::length_error for
  /// more than 2^32 - 1 chunks.
  template <class F>
  void parallel_for(std::size_t n, std::size_t chunk, F&& fn) {
    if (n == 0) return;
    chunk = std::max<std::size_t>(chunk, 1);
    if (workers_ == 1 || n <= chunk) {
      for (std::size_t b = 0; b < n; b += chunk) fn(0, b, std::min(n, b + chunk));
      return;
    }
    dispatch(Job{&fn, &invoke<std::remove_reference_t<F>>, n, chunk, false});
  }

  /// Calls fn(worker) exactly once on each worker, concurrently, the caller running worker 0.
  /// Unlike parallel_for this waits for every worker to run. Exceptions are rethrown as by
  /// parallel_for.
  template <class F>
  void for_each_worker(F&& fn) {
    if (workers_ == 1) {
      fn(0);
      return;
    }
    auto each = [&fn](int worker, std::size_t, std::size_t) { fn(worker); };
    dispatch(Job{&each, &invoke<decltype(each)>, static_cast<std::size_t>(workers_), 1, true});
  }

 private:
  struct Job {
    void* fn;
    void (*call)(void*, int, std::size_t, std::size_t);
    std::size_t n;
    std::size_t chunk;
    bool once_per_worker;  // chunk w runs on worker w: nobody takes another's range
  };

  // One worker's home range of chunk indices [next, end) as tickets (see ticket()); on its own
  // cache line, since its owner bumps `next` for every chunk.
  struct alignas(64) HomeRange {
    std::atomic<std::uint64_t> next{0};
    std::atomic<std::uint64_t> end{0};
  };

  // A range's ticket holds the call's generation (high 32 bits) and the next chunk index of the
  // range (low 32 bits): claiming a chunk is one compare-and-swap that fails for a worker still
  // holding an earlier call's generation, so a late worker can never run (or even look at) a
  // call that has returned.
  static constexpr std::uint64_t kIndexBits = 32;
  static constexpr std::uint64_t kIndexMask = (std::uint64_t{1} << kIndexBits) - 1;
  static std::uint64_t ticket(std::uint64_t generation, std::size_t index) noexcept {
    return (generation << kIndexBits) | static_cast<std::uint64_t>(index);
  }

  void dispatch(const Job& job) {
    const std::size_t chunks = (job.n + job.chunk - 1) / job.chunk;
    if (chunks > kIndexMask) {
      throw std::length_error("amppi::ThreadPool: " + std::to_string(chunks) +
                              " chunks (at most 2^32 - 1 per call)");
    }
    job_ = job;
    const auto workers = static_cast<std::size_t>(workers_);
    const std::uint64_t generation = (generation_.load(std::memory_order_relaxed) + 1) & kIndexMask;
    undone_.store(static_cast<std::uint32_t>(chunks), std::memory_order_relaxed);
    for (std::size_t w = 0; w < workers; ++w) {
      ranges_[w].end.store(ticket(generation, (w + 1) * chunks / workers),
                           std::memory_order_relaxed);
      ranges_[w].next.store(ticket(generation, w * chunks / workers), std::memory_order_release);
    }
    {
      std::lock_guard lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    run(generation, 0);
    // Join: wait for the chunks others have started, never for a worker that has not started.
    // Briefly spinning, then blocked: a worker preempted inside its chunk (by the controller or
    // another process) can then run on this core instead of waiting behind that thread, which
    // the kernel does only for an idle core. Polling here as long as the workers do (1 ms)
    // made the real-time runs' plans late 1.7 % of the time instead of 0.1 % (load.py, door
    // alone, one run each; optimisation max 109 ms against 75).
    pause_until([&] { return undone_.load(std::memory_order_acquire) == 0; });
    for (std::uint32_t left = undone_.load(std::memory_order_acquire); left != 0;
         left = undone_.load(std::memory_order_acquire)) {
      undone_.wait(left, std::memory_order_acquire);
    }
    if (error_) {
      std::exception_ptr e = std::exchange(error_, nullptr);
      std::rethrow_exception(e);
    }
  }

  template <class F>
  static void invoke(void* fn, int worker, std::size_t begin, std::size_t end) {
    (*static_cast<F*>(fn))(worker, begin, end);
  }

  /// Claims the next chunk of range r for `generation`; false when the range is done or belongs
  /// to another call.
  bool claim(HomeRange& r, std::uint64_t generation, std::size_t& chunk) {
    std::uint64_t next = r.next.load(std::memory_order_acquire);
    for (;;) {
      if ((next >> kIndexBits) != generation) return false;
      // `end` was stored before `next` (release/acquire), so it is this call's or a later one's.
      const std::uint64_t end = r.end.load(std::memory_order_relaxed);
      if ((end >> kIndexBits) != generation || next >= end) return false;
      if (r.next.compare_exchange_weak(next, next + 1, std::memory_order_acq_rel,
                                       std::memory_order_acquire)) {
        chunk = static_cast<std::size_t>(next & kIndexMask);
        return true;
      }
    }
  }

  /// Runs chunks of the call `generation`: own range first, then the others' in turn.
  void run(std::uint64_t generation, int worker) {
    const auto workers = static_cast<std::size_t>(workers_);
    const auto self = static_cast<std::size_t>(worker);
    std::size_t c = 0;
    // job_ is read only after a successful claim: the call is then live and job_ is its own
    // (the caller writes the next job only after every chunk is done). A worker that claims
    // nothing of its own range is in a parallel_for or in a call that is over: in a
    // for_each_worker its own chunk waits for it alone.
    bool steal = true;
    std::size_t done = 0;  // chunks this worker finished (the call stays live until counted)
    for (std::size_t i = 0; i < workers && steal; ++i) {
      HomeRange& range = ranges_[(self + i) % workers];
      while (claim(range, generation, c)) {
        const Job& job = job_;
        steal = !job.once_per_worker;
        const std::size_t begin = c * job.chunk;
        try {
          job.call(job.fn, worker, begin, std::min(job.n, begin + job.chunk));
        } catch (...) {
          {
            std::lock_guard lock(error_mutex_);
            if (!error_) error_ = std::current_exception();
          }
          cancel(generation);
        }
        ++done;
      }
    }
    // Counted once, at the end: a shared counter bumped at every chunk would move its cache
    // line between the cores that often.
    if (done > 0) {
      const auto count = static_cast<std::uint32_t>(done);
      // job_ may change from here on; the caller may be blocked waiting for the last chunks.
      if (undone_.fetch_sub(count, std::memory_order_acq_rel) == count && worker != 0) {
        undone_.notify_one();
      }
    }
  }

  /// After an exception: the chunks nobody has claimed yet are dropped (counted as done).
  void cancel(std::uint64_t generation) {
    for (HomeRange& r : ranges_) {
      std::uint64_t next = r.next.load(std::memory_order_acquire);
      const std::uint64_t end = r.end.load(std::memory_order_relaxed);
      while ((next >> kIndexBits) == generation && next < end) {
        if (r.next.compare_exchange_weak(next, end, std::memory_order_acq_rel,
                                         std::memory_order_acquire)) {
          undone_.fetch_sub(static_cast<std::uint32_t>(end - next), std::memory_order_acq_rel);
          break;
        }
      }
    }
  }

  void worker_loop(int worker) {
    std::uint64_t seen = 0;
    for (;;) {
      // Spin (the solver forks several times per iteration, and a worker done early waits
      // for the others' last chunk and the caller's serial step), then sleep.
      std::uint64_t gen = seen;
      spin_until(
          [&] {
            gen = generation_.load(std::memory_order_acquire);
            return gen != seen;
          },
          kWorkerYieldBudget);
      if (gen == seen) {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
        gen = generation_.load(std::memory_order_acquire);
      }
      seen = gen;
      if (stopping_.load(std::memory_order_relaxed)) return;
      // A call that is already over fails every claim: the worker then waits for the next.
      run(gen & kIndexMask, worker);
    }
  }

  // Waiting: first kPauses polls with a pause between them (~20 us on this project's machines:
  // the solver's phases follow each other that closely, and a sched_yield costs a system call
  // each time), then polls with sched_yield (which lets any other runnable thread have the
  // core) until the budget has passed since the wait began, then block. Measured on the
  // paper's door update (2 workers, ~0.3 ms rollouts, 10 phases per update): a worker done
  // early waits about a rollout for the next phase; with 20 yields (~50 us) it slept in most
  // phases and started each one ~40 us late (0.35-0.42 ms per update), with a 1 ms budget
  // 0.01-0.1 ms per update. The caller's join polls no longer than the pauses (see
  // parallel_for). Idle, a worker burns at most one budget before it sleeps.
  static constexpr int kPauses = 1000;
  static constexpr std::chrono::microseconds kWorkerYieldBudget{1000};

  /// Polls done() kPauses times with a pause between; whether it became true.
  template <class Done>
  static bool pause_until(Done&& done) {
    for (int spin = 0; spin < kPauses; ++spin) {
      if (done()) return true;
      cpu_relax();
    }
    return done();
  }

  /// pause_until, then polls done() with sched_yield until `budget` has passed.
  template <class Done>
  static void spin_until(Done&& done, std::chrono::microseconds budget) {
    if (pause_until(done)) return;
    const auto start = std::chrono::steady_clock::now();
    while (!done() && std::chrono::steady_clock::now() - start < budget) {
      std::this_thread::yield();
    }
  }

  static void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
  }

  int workers_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<std::uint64_t> generation_{0};
  std::vector<HomeRange> ranges_;
  std::atomic<std::uint32_t> undone_{0};  // chunks of the live call not yet finished
  Job job_{nullptr, nullptr, 0, 1, false};
  std::atomic<bool> stopping_{false};
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

}  // namespace amppi
