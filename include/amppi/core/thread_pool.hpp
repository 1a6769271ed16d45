// A small fork-join thread pool owned by one solver: parallel_for over an index range, with the
// calling thread working as worker 0. Results never depend on which worker ran an index.
#pragma once

#include <algorithm>
#include <atomic>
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
/// worker, for work that must stay where earlier work left its data.
///
/// Scheduling: the chunks are split into one contiguous home range per worker; a worker runs its
/// own range first, then takes what is left of the others' (so a slow rollout does not stall the
/// rest). The same n and chunk give each worker the same home range every call, so data a worker
/// wrote for chunk c in one call is still in its cache when it handles c again (an index handed
/// to whichever worker is free would move every sample buffer between cores each iteration).
/// `worker` in [0, size()) indexes per-worker scratch. Workers spin briefly before sleeping, which keeps the fork/join latency at a few
/// microseconds between the solver's phases without burning a core while the solver is idle.
/// One parallel_for at a time: the pool is not meant to be shared between callers.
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
      stopping_ = true;
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }

  /// Number of workers, the calling thread included.
  [[nodiscard]] int size() const noexcept { return workers_; }

  /// Runs fn(worker, begin, end) over [0, n) in chunks of `chunk` indices (the last may be
  /// shorter). Exceptions thrown by fn are rethrown here (the first one) after all workers stop.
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
  /// Exceptions are rethrown as by parallel_for.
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
    bool once_per_worker;  // call fn once on each worker instead of handing out chunks
  };

  void dispatch(const Job& job) {
    job_ = &job;
    const std::size_t chunks = (job.n + job.chunk - 1) / job.chunk;
    const auto workers = static_cast<std::size_t>(workers_);
    for (std::size_t w = 0; w < workers; ++w) {
      ranges_[w].next.store(w * chunks / workers, std::memory_order_relaxed);
      ranges_[w].end = (w + 1) * chunks / workers;
    }
    busy_.store(workers_ - 1, std::memory_order_relaxed);
    {
      std::lock_guard lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    run(job, 0);
    // Join: the helpers finish their last chunk and decrement busy_.
    for (int spin = 0; busy_.load(std::memory_order_acquire) != 0; ++spin) {
      if (spin < kPauses) {
        cpu_relax();
      } else {
        std::this_thread::yield();
      }
    }
    job_ = nullptr;
    if (error_) {
      std::exception_ptr e = std::exchange(error_, nullptr);
      std::rethrow_exception(e);
    }
  }

  template <class F>
  static void invoke(void* fn, int worker, std::size_t begin, std::size_t end) {
    (*static_cast<F*>(fn))(worker, begin, end);
  }

  void run(const Job& job, int worker) {
    if (job.once_per_worker) {
      try {
        const auto w = static_cast<std::size_t>(worker);
        job.call(job.fn, worker, w, w + 1);
      } catch (...) {
        std::lock_guard lock(error_mutex_);
        if (!error_) error_ = std::current_exception();
      }
      return;
    }
    // Own range first, then the others' in turn.
    const auto workers = static_cast<std::size_t>(workers_);
    for (std::size_t i = 0; i < workers; ++i) {
      HomeRange& range = ranges_[(static_cast<std::size_t>(worker) + i) % workers];
      for (;;) {
        const std::size_t c = range.next.fetch_add(1, std::memory_order_relaxed);
        if (c >= range.end) break;
        const std::size_t begin = c * job.chunk;
        try {
          job.call(job.fn, worker, begin, std::min(job.n, begin + job.chunk));
        } catch (...) {
          std::lock_guard lock(error_mutex_);
          if (!error_) error_ = std::current_exception();
          for (std::size_t v = 0; v < workers; ++v) {  // stop handing out work
            ranges_[v].next.store(ranges_[v].end, std::memory_order_relaxed);
          }
          return;
        }
      }
    }
  }

  void worker_loop(int worker) {
    std::uint64_t seen = 0;
    for (;;) {
      // Spin a little (the solver forks several times per iteration), then sleep.
      std::uint64_t gen = generation_.load(std::memory_order_acquire);
      for (int spin = 0; gen == seen && spin < kPauses + kYields; ++spin) {
        if (spin < kPauses) {
          cpu_relax();
        } else {
          std::this_thread::yield();
        }
        gen = generation_.load(std::memory_order_acquire);
      }
      if (gen == seen) {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
        gen = generation_.load(std::memory_order_acquire);
      }
      seen = gen;
      if (stopping_) return;
      run(*job_, worker);
      busy_.fetch_sub(1, std::memory_order_acq_rel);
    }
  }

  // Waiting: first kPauses polls with a pause between them (~10 us: the solver's phases follow
  // each other that closely, and a sched_yield costs a system call each time), then kYields
  // polls with sched_yield, then sleep on the condition variable.
  static constexpr int kPauses = 1000;
  static constexpr int kYields = 2000;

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
  // One worker's home range of chunk indices [next, end); on its own cache line, since its
  // owner bumps `next` for every chunk.
  struct alignas(64) HomeRange {
    std::atomic<std::size_t> next{0};
    std::size_t end = 0;
  };
  std::vector<HomeRange> ranges_;
  std::atomic<int> busy_{0};
  const Job* job_ = nullptr;
  bool stopping_ = false;
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

}  // namespace amppi
