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
/// [0, n) and returns when all are done. Chunks are handed out dynamically (an atomic counter),
/// so a slow rollout does not stall the others; `worker` in [0, size()) indexes per-worker
/// scratch. Workers spin briefly before sleeping, which keeps the fork/join latency at a few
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
    Job job{&fn, &invoke<std::remove_reference_t<F>>, n, chunk};
    job_ = &job;
    next_.store(0, std::memory_order_relaxed);
    busy_.store(workers_ - 1, std::memory_order_relaxed);
    {
      std::lock_guard lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    run(job, 0);
    // Join: the helpers finish their last chunk and decrement busy_.
    while (busy_.load(std::memory_order_acquire) != 0) {
      std::this_thread::yield();
    }
    job_ = nullptr;
    if (error_) {
      std::exception_ptr e = std::exchange(error_, nullptr);
      std::rethrow_exception(e);
    }
  }

 private:
  struct Job {
    void* fn;
    void (*call)(void*, int, std::size_t, std::size_t);
    std::size_t n;
    std::size_t chunk;
  };

  template <class F>
  static void invoke(void* fn, int worker, std::size_t begin, std::size_t end) {
    (*static_cast<F*>(fn))(worker, begin, end);
  }

  void run(const Job& job, int worker) {
    for (;;) {
      const std::size_t begin = next_.fetch_add(job.chunk, std::memory_order_relaxed);
      if (begin >= job.n) return;
      try {
        job.call(job.fn, worker, begin, std::min(job.n, begin + job.chunk));
      } catch (...) {
        std::lock_guard lock(error_mutex_);
        if (!error_) error_ = std::current_exception();
        next_.store(job.n, std::memory_order_relaxed);  // stop handing out work
        return;
      }
    }
  }

  void worker_loop(int worker) {
    std::uint64_t seen = 0;
    for (;;) {
      // Spin a little (the solver forks several times per iteration), then sleep.
      std::uint64_t gen = generation_.load(std::memory_order_acquire);
      for (int spin = 0; gen == seen && spin < kSpins; ++spin) {
        std::this_thread::yield();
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

  static constexpr int kSpins = 2000;

  int workers_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<std::size_t> next_{0};
  std::atomic<int> busy_{0};
  const Job* job_ = nullptr;
  bool stopping_ = false;
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

}  // namespace amppi
