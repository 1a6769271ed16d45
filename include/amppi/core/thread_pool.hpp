// A small fork-join thread pool owned by one solver: parallel_for over an index range, with the
// calling thread working as worker 0. Results never depend on which worker ran an index.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__linux__)
#include <pthread.h>
#include <time.h>
#endif

namespace amppi {

/// The chunk of a ThreadPool::parallel_for_with_backups that a BackupTask's run() is working
/// on: whether another worker has finished it meanwhile (run() may then return at once; what
/// it wrote is dropped).
class ChunkRun {
 public:
  /// True once another run of the same chunk has been committed.
  [[nodiscard]] bool superseded() const noexcept {
    return committed_ != nullptr && committed_->load(std::memory_order_relaxed) >= generation_;
  }
  /// Whether this run is a backup: the chunk was started by another worker that has not
  /// finished it.
  [[nodiscard]] bool backup() const noexcept { return backup_; }

 private:
  friend class ThreadPool;
  ChunkRun(const std::atomic<std::uint64_t>* committed, std::uint64_t generation, bool backup)
      : committed_(committed), generation_(generation), backup_(backup) {}
  const std::atomic<std::uint64_t>* committed_;
  std::uint64_t generation_;
  bool backup_;
};

/// Work for ThreadPool::parallel_for_with_backups, in three parts per chunk c on worker w:
/// - `prepare(w, c)` copies what the chunk needs of the caller's data into worker w's own
///   storage; the caller's data stays unchanged while it runs. Keep it to copies.
/// - `run(w, c, const ChunkRun&)` does the work, reading only what prepare copied, worker w's
///   own storage and data that never changes while the pool lives, and writing only worker w's
///   own storage. It may run on two workers at once (the chunk's backup) and may outlive the
///   call that started it, so it must not touch anything else.
/// - `commit(w, c)` publishes worker w's results for c into the caller's data: called once per
///   chunk, by the first worker to finish it, while the call is live.
/// The task is copied (so trivially copyable, at most 64 bytes: a pointer or two).
template <class T>
concept BackupTask =
    std::is_trivially_copyable_v<T> && sizeof(T) <= 64 && alignof(T) <= alignof(std::max_align_t) &&
    requires(const T& task, int worker, std::size_t chunk, const ChunkRun& run) {
      task.prepare(worker, chunk);
      task.run(worker, chunk, run);
      task.commit(worker, chunk);
    };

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
/// already started is waited for. `parallel_for_with_backups` does not wait for that either:
/// the caller, with nothing left to claim, runs a started chunk again once it has taken about
/// twice a chunk's usual time and its runner's thread has stopped getting CPU time (on Linux;
/// elsewhere the time alone decides), and the first run to finish is committed (MapReduce's
/// backup tasks; the work is split into prepare / run / commit for it, see BackupTask). The
/// CPU-time test matters: on time alone, in the door example in real time (the controller
/// preempting the workers for short spells), 2576 of 11220 calls had a backup and 42 of the
/// backups won. Beside a busy loop in the same session (3 threads on 2 cores), the pendulum's
/// update on 2 workers is then 1.2x as fast as on one, where plain chunks read 1.0-1.1x (a
/// worker descheduled inside a chunk held the call for the other thread's time slice); with
/// the loop in a session of its own (autogroup: the process gets one core) both read 1.0x.
/// Workers poll for up to a millisecond before sleeping (yielding the core to any other
/// runnable thread after the first ~20 us), which keeps the fork latency at a few microseconds
/// between the solver's phases without burning a core while the solver is idle; the caller's
/// join spins ~20 us, then blocks (in a backup call, until a commit or the next backup check).
/// One call at a time: the pool is not meant to be shared between callers.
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
    clocks_.assign(static_cast<std::size_t>(workers), kNoClock);
#if defined(__linux__)
    for (int w = 1; w < workers; ++w) {
      clockid_t id{};
      pthread_t thread = threads_[static_cast<std::size_t>(w - 1)].native_handle();
      if (pthread_getcpuclockid(thread, &id) == 0) {
        clocks_[static_cast<std::size_t>(w)] = static_cast<std::int64_t>(id);
      }
      // As `ps -L`, `top -H` and debuggers show it (15 characters at most).
      const std::string name = ("amppi-worker-" + std::to_string(w)).substr(0, 15);
      pthread_setname_np(thread, name.c_str());
    }
#endif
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

  /// The first chunk of worker w's home range in a call over `chunks` chunks (w in [0, size()];
  /// home_begin(size(), chunks) == chunks): worker w's range is [home_begin(w), home_begin(w +
  /// 1)), the same in every call over that many chunks. A caller that splits later work the same
  /// way gives each worker the data it wrote before (see the scheduling note above).
  [[nodiscard]] std::size_t home_begin(int w, std::size_t chunks) const noexcept {
    return static_cast<std::size_t>(w) * chunks / static_cast<std::size_t>(workers_);
  }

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

  /// Runs task over chunks [0, chunks) (see BackupTask) and returns when every chunk has been
  /// committed. The caller, with nothing left to claim, runs again, as a backup, a chunk that a
  /// worker started longer ago than about twice a chunk's usual time and that is not getting
  /// CPU time (descheduled by another process, say); whichever run finishes first is committed,
  /// the other sees ChunkRun::superseded() and its results are dropped. So no call waits for a
  /// worker that is not running, even one holding a started chunk, and a run may outlive the
  /// call that began it (see wait_idle()). Exceptions are rethrown as by parallel_for.
  template <BackupTask T>
  void parallel_for_with_backups(std::size_t chunks, const T& task) {
    if (chunks == 0) return;
    if (workers_ == 1 || chunks == 1) {
      const ChunkRun alone(nullptr, 0, false);
      for (std::size_t c = 0; c < chunks; ++c) {
        task.prepare(0, c);
        task.run(0, c, alone);
        task.commit(0, c);
      }
      return;
    }
    if (chunks > chunk_capacity_) reserve_backup_chunks(chunks);
    Job job{nullptr, nullptr, chunks, 1, false};
    job.backup = BackupJob{
        &task,
        [](const void* from, void* to) { ::new (to) T(*static_cast<const T*>(from)); },
        [](const void* t, int w, std::size_t c) { task_of<T>(t).prepare(w, c); },
        [](const void* t, int w, std::size_t c, const ChunkRun& r) { task_of<T>(t).run(w, c, r); },
        [](const void* t, int w, std::size_t c) { task_of<T>(t).commit(w, c); },
        backup_after_ns_};
    dispatch_backups(job);
  }

  /// Makes room for parallel_for_with_backups calls of up to `chunks` chunks, so that they
  /// allocate nothing (a larger call grows the room itself, after wait_idle()).
  void reserve_backup_chunks(std::size_t chunks) {
    if (chunks <= chunk_capacity_) return;
    wait_idle();
    chunk_states_ = std::make_unique<ChunkState[]>(chunks);
    chunk_capacity_ = chunks;
  }

  /// Returns once no worker is still running a chunk of an earlier call (the run of a chunk that
  /// a backup finished first may go on after parallel_for_with_backups returned). Call it
  /// before changing or destroying what such runs use: the workers' own storage.
  void wait_idle() const {
    pause_until([&] { return active_.load(std::memory_order_acquire) == 0; });
    while (active_.load(std::memory_order_acquire) != 0) std::this_thread::yield();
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
  // A parallel_for_with_backups call: where the caller's task is, how to copy it, its three
  // parts called on a copy, and how long a started chunk may run before it gets a backup.
  struct BackupJob {
    const void* task = nullptr;  // null: not a backup call
    void (*copy)(const void* from, void* to) = nullptr;
    void (*prepare)(const void*, int, std::size_t) = nullptr;
    void (*run)(const void*, int, std::size_t, const ChunkRun&) = nullptr;
    void (*commit)(const void*, int, std::size_t) = nullptr;
    std::int64_t backup_after_ns = 0;
  };
  struct Job {
    void* fn;
    void (*call)(void*, int, std::size_t, std::size_t);
    std::size_t n;
    std::size_t chunk;
    bool once_per_worker;  // chunk w runs on worker w: nobody takes another's range
    BackupJob backup{};
  };

  // One chunk of parallel_for_with_backups, on its own cache line. Each field holds the serial
  // of the last call (generation_, never reset) in which that happened, so nothing needs
  // clearing between calls: started (the original run began, after its prepare), backed_up
  // (a backup began), committed (a run won the right to commit), published (its commit is
  // written).
  struct alignas(64) ChunkState {
    std::atomic<std::uint64_t> started{0};
    std::atomic<std::uint64_t> backed_up{0};
    std::atomic<std::uint64_t> committed{0};
    std::atomic<std::uint64_t> published{0};
    std::atomic<std::int64_t> start_ns{0};  // when the original run began
    std::atomic<int> runner{0};             // the worker running the original
    std::atomic<std::int64_t> ran_ns{0};    // how long the committed run took
  };
  // A task copy in a worker's frame.
  struct alignas(std::max_align_t) TaskCopy {
    std::byte bytes[64];
  };
  template <class T>
  static const T& task_of(const void* copy) {
    return *std::launder(static_cast<const T*>(copy));
  }
  static std::int64_t now_ns() noexcept {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }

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

  /// Opens the next call over `chunks` chunks of `job`: checks the count, stores the job, calls
  /// `before_publish(generation)` (the call's own counters, while no worker can see the call),
  /// gives each worker its home range, publishes the generation and wakes the workers. Returns
  /// the call's serial (the new value of generation_).
  template <class BeforePublish>
  std::uint64_t open_call(const Job& job, std::size_t chunks, BeforePublish&& before_publish) {
    if (chunks > kIndexMask) {
      throw std::length_error("amppi::ThreadPool: " + std::to_string(chunks) +
                              " chunks (at most 2^32 - 1 per call)");
    }
    job_ = job;
    const auto workers = static_cast<std::size_t>(workers_);
    const std::uint64_t serial = generation_.load(std::memory_order_relaxed) + 1;
    const std::uint64_t generation = serial & kIndexMask;
    before_publish(generation);
    for (std::size_t w = 0; w < workers; ++w) {
      const int worker = static_cast<int>(w);
      ranges_[w].end.store(ticket(generation, home_begin(worker + 1, chunks)),
                           std::memory_order_relaxed);
      ranges_[w].next.store(ticket(generation, home_begin(worker, chunks)),
                            std::memory_order_release);
    }
    {
      std::lock_guard lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    return serial;
  }

  void dispatch(const Job& job) {
    const std::size_t chunks = (job.n + job.chunk - 1) / job.chunk;
    const std::uint64_t serial = open_call(job, chunks, [&](std::uint64_t) {
      undone_.store(static_cast<std::uint32_t>(chunks), std::memory_order_relaxed);
    });
    run(serial, 0);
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

  /// Runs chunks of the call `serial` (a value of generation_): own range first, then the
  /// others' in turn.
  void run(std::uint64_t serial, int worker) {
    const std::uint64_t generation = serial & kIndexMask;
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
        if (job.backup.task != nullptr) {
          // The call stays live until chunk c is committed, which cannot happen before this
          // worker has prepared it: so job_ and the task can still be copied.
          const Job copy = job;
          TaskCopy task;
          copy.backup.copy(copy.backup.task, task.bytes);
          run_backups(serial, worker, copy, task.bytes, &c);
          return;
        }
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

  /// Claims every chunk of call `generation` that nobody has claimed yet, range by range,
  /// calling on_claimed(first, last) for each range's [first, last) so taken.
  template <class OnClaimed>
  void claim_the_rest(std::uint64_t generation, OnClaimed&& on_claimed) {
    for (HomeRange& r : ranges_) {
      std::uint64_t next = r.next.load(std::memory_order_acquire);
      const std::uint64_t end = r.end.load(std::memory_order_relaxed);
      while ((next >> kIndexBits) == generation && next < end) {
        if (r.next.compare_exchange_weak(next, end, std::memory_order_acq_rel,
                                         std::memory_order_acquire)) {
          on_claimed(static_cast<std::size_t>(next & kIndexMask),
                     static_cast<std::size_t>(end & kIndexMask));
          break;
        }
      }
    }
  }

  /// After an exception: the chunks nobody has claimed yet are dropped (counted as done).
  void cancel(std::uint64_t generation) {
    claim_the_rest(generation, [&](std::size_t first, std::size_t last) {
      undone_.fetch_sub(static_cast<std::uint32_t>(last - first), std::memory_order_acq_rel);
    });
  }

  void dispatch_backups(const Job& job) {
    const std::size_t chunks = job.n;
    const std::uint64_t serial = open_call(job, chunks, [&](std::uint64_t generation) {
      preparing_.store(ticket(generation, 0), std::memory_order_relaxed);
    });
    const std::uint64_t generation = serial & kIndexMask;
    run_backups(serial, 0, job, job.backup.task, nullptr);
    // Every chunk is committed; wait for the commits being written (copies), then close the
    // call to backups that have not begun their prepare.
    for (std::size_t c = 0; c < chunks; ++c) {
      const ChunkState& state = chunk_states_[c];
      pause_until([&] { return state.published.load(std::memory_order_acquire) >= serial; });
      while (state.published.load(std::memory_order_acquire) < serial) std::this_thread::yield();
    }
    for (std::uint64_t open = ticket(generation, 0);
         !preparing_.compare_exchange_weak(open, open | kClosed, std::memory_order_acq_rel,
                                           std::memory_order_relaxed);
         open = ticket(generation, 0)) {
      cpu_relax();
    }
    // The next call's backups wait about twice the mean chunk time (a quarter new each call).
    std::int64_t total = 0;
    for (std::size_t c = 0; c < chunks; ++c) {
      total += chunk_states_[c].ran_ns.load(std::memory_order_relaxed);
    }
    const std::int64_t mean = total / static_cast<std::int64_t>(chunks);
    chunk_ns_ = chunk_ns_ < 0 ? mean : (3 * chunk_ns_ + mean) / 4;
    backup_after_ns_ = std::clamp<std::int64_t>(2 * chunk_ns_ + kBackupSlackNs, kBackupSlackNs,
                                                kBackupAfterMaxNs);
    if (error_) {
      std::exception_ptr e = std::exchange(error_, nullptr);
      std::rethrow_exception(e);
    }
  }

  /// A worker's part of parallel_for_with_backups call `serial`: `first` (if any, already
  /// claimed), then what it can claim; on the caller, then backups until every chunk is
  /// committed.
  void run_backups(std::uint64_t serial, int worker, const Job& job, const void* task,
                   const std::size_t* first) {
    const std::uint64_t generation = serial & kIndexMask;
    if (first != nullptr) run_original(serial, worker, job, task, *first);
    const auto workers = static_cast<std::size_t>(workers_);
    const auto self = static_cast<std::size_t>(worker);
    std::size_t c = 0;
    for (std::size_t i = 0; i < workers; ++i) {
      HomeRange& range = ranges_[(self + i) % workers];
      while (claim(range, generation, c)) run_original(serial, worker, job, task, c);
    }
    // Only the caller runs backups. A worker waiting here would spin on the core (sleeping,
    // it would start the next call late: ~40 us a phase), and a spinning worker makes the
    // runner it watches look stopped when the two share a CPU quota (an autogroup beside a busy
    // loop: the pool read 0.89-0.96x there, against 0.99-1.01x without backups). A backup of
    // the caller's own chunk would save little anyway: the call ends after the caller's serial
    // part, whenever the caller gets its core back.
    if (worker != 0) return;
    constexpr std::size_t none = ~std::size_t{0};
    std::size_t open = 0;  // chunks below it are committed
    // A chunk past its time gets a backup only if its runner is not running: its CPU time,
    // sampled twice a probe apart (the caller asleep between), must have grown by less than a
    // quarter of the wall time; a runner preempted for a moment, or moved to another core, is
    // left alone. Probes of at least 0.5 ms: with 50 us, beside a busy loop in another session
    // (the process's threads sharing one core's worth), the pool read 0.87-1.03x for 0.98-1.07x
    // without backups, a worker waiting for its group's turn taken for stopped.
    std::size_t probed = none;
    std::int64_t probe_wall = 0, probe_cpu = 0;
    const std::int64_t probe_ns =
        std::max<std::int64_t>(kProbeMinNs, job.backup.backup_after_ns / 8);
    std::int64_t idle_since = now_ns();  // since when nothing was done
    for (;;) {
      while (open < job.n &&
             chunk_states_[open].committed.load(std::memory_order_acquire) >= serial) {
        ++open;
      }
      if (open == job.n) return;
      std::size_t due = none;
      const std::int64_t now = now_ns();
      std::int64_t next_due = now + job.backup.backup_after_ns;  // for a chunk not started yet
      for (std::size_t k = open; k < job.n && due == none; ++k) {
        const ChunkState& state = chunk_states_[k];
        if (state.committed.load(std::memory_order_acquire) >= serial) continue;
        if (state.started.load(std::memory_order_acquire) != serial ||
            state.backed_up.load(std::memory_order_relaxed) >= serial) {
          continue;
        }
        const std::int64_t at =
            state.start_ns.load(std::memory_order_relaxed) + job.backup.backup_after_ns;
        if (at > now) {
          next_due = std::min(next_due, at);
          continue;
        }
        if (probed == k && now - probe_wall < probe_ns) {
          next_due = std::min(next_due, probe_wall + probe_ns);
          continue;
        }
        const std::int64_t cpu = cpu_time_ns(state.runner.load(std::memory_order_relaxed));
        if (cpu < 0 || (probed == k && 4 * (cpu - probe_cpu) < now - probe_wall)) {
          due = k;  // not running (or no CPU clock to tell: the time alone decides)
        } else {    // a new probe, or the runner ran: look again a probe later
          probed = k;
          probe_wall = now;
          probe_cpu = cpu;
          next_due = std::min(next_due, now + probe_ns);
        }
      }
      if (due != none) {
        run_backup(serial, worker, job, task, due);
        idle_since = now_ns();
      } else if (now - idle_since < kSpinNs) {
        for (int i = 0; i < 16; ++i) cpu_relax();
      } else {
        // The caller blocks until a chunk is committed or the next backup falls due: a core
        // left idle is where the kernel can move a worker that another thread preempted (the
        // controller, say); polling here as the workers do made 1-3 % of the real-time runs'
        // plans late instead of 0-0.3 % (load.py, every experiment alone and beside a busy
        // loop).
        wait_for_commit(serial, open, job.n, next_due);
      }
    }
  }

  /// The caller's sleep in a backup call: until a chunk from `open` on is committed (a worker
  /// that commits one while the caller sleeps wakes it) or the steady clock reaches `until_ns`.
  void wait_for_commit(std::uint64_t serial, std::size_t open, std::size_t chunks,
                       std::int64_t until_ns) {
    const auto some_committed = [&] {
      for (std::size_t k = open; k < chunks; ++k) {
        if (chunk_states_[k].committed.load(std::memory_order_seq_cst) >= serial) return true;
      }
      return false;
    };
    const std::chrono::steady_clock::time_point until{std::chrono::nanoseconds(until_ns)};
    std::unique_lock lock(commit_mutex_);
    // Sequentially consistent with the committed flags' compare-and-swap (win) and the load in
    // notify_caller: either the scan below sees the commit, or the committer sees
    // caller_waiting_ and notifies (after taking the mutex, so once this thread waits).
    caller_waiting_.store(true, std::memory_order_seq_cst);
    while (!some_committed() && std::chrono::steady_clock::now() < until) {
      commit_wake_.wait_until(lock, until);
    }
    caller_waiting_.store(false, std::memory_order_relaxed);
  }

  /// CPU time of worker w's thread [ns]; -1 where it cannot be read. Never asked of the caller
  /// (worker 0): only the caller runs backups, and its own chunks are done by then.
  std::int64_t cpu_time_ns(int w) const {
    const std::int64_t clock = clocks_[static_cast<std::size_t>(w)];
#if defined(__linux__)
    timespec t{};
    if (clock != kNoClock && clock_gettime(static_cast<clockid_t>(clock), &t) == 0) {
      return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
    }
#else
    (void)clock;
#endif
    return -1;
  }

  /// After a commit: wakes the caller if it sleeps in wait_for_commit.
  void notify_caller() {
    if (caller_waiting_.load(std::memory_order_seq_cst)) {
      { std::lock_guard lock(commit_mutex_); }
      commit_wake_.notify_one();
    }
  }

  /// The first run of chunk c, claimed by this worker: prepare (the call is live until c is
  /// committed), mark it started, run it.
  void run_original(std::uint64_t serial, int worker, const Job& job, const void* task,
                    std::size_t c) {
    ChunkState& state = chunk_states_[c];
    try {
      job.backup.prepare(task, worker, c);
    } catch (...) {
      fail(serial, c);
      return;
    }
    const std::int64_t start = now_ns();
    state.start_ns.store(start, std::memory_order_relaxed);
    state.runner.store(worker, std::memory_order_relaxed);
    state.started.store(serial, std::memory_order_release);
    run_chunk(serial, worker, job, task, c, start, false);
  }

  /// A backup of chunk c, unless another worker began one or c is committed meanwhile.
  void run_backup(std::uint64_t serial, int worker, const Job& job, const void* task,
                  std::size_t c) {
    ChunkState& state = chunk_states_[c];
    std::uint64_t seen = state.backed_up.load(std::memory_order_relaxed);
    if (seen >= serial || !state.backed_up.compare_exchange_strong(seen, serial,
                                                                   std::memory_order_acq_rel)) {
      return;
    }
    // The prepare reads the caller's data: only while the call cannot end (see close).
    if (!enter_prepare(serial & kIndexMask)) return;
    if (state.committed.load(std::memory_order_acquire) >= serial) {
      preparing_.fetch_sub(1, std::memory_order_acq_rel);
      return;
    }
    const std::int64_t start = now_ns();
    try {
      job.backup.prepare(task, worker, c);
    } catch (...) {
      preparing_.fetch_sub(1, std::memory_order_acq_rel);
      fail(serial, c);
      return;
    }
    preparing_.fetch_sub(1, std::memory_order_acq_rel);
    run_chunk(serial, worker, job, task, c, start, true);
  }

  /// Runs chunk c and, if no other run of it has won, commits it.
  void run_chunk(std::uint64_t serial, int worker, const Job& job, const void* task,
                 std::size_t c, std::int64_t start, bool backup) {
    ChunkState& state = chunk_states_[c];
    try {
      job.backup.run(task, worker, c, ChunkRun(&state.committed, serial, backup));
    } catch (...) {
      fail(serial, c);
      return;
    }
    if (!win(state, serial)) return;  // the other run was first: drop this one
    state.ran_ns.store(now_ns() - start, std::memory_order_relaxed);
    try {
      job.backup.commit(task, worker, c);
    } catch (...) {
      record_error();
      cancel_backups(serial);
    }
    state.published.store(serial, std::memory_order_release);
    notify_caller();
  }

  /// Whether this run is the first of its chunk to finish in call `serial`.
  static bool win(ChunkState& state, std::uint64_t serial) {
    std::uint64_t seen = state.committed.load(std::memory_order_acquire);
    while (seen < serial) {
      if (state.committed.compare_exchange_weak(seen, serial, std::memory_order_seq_cst,
                                                std::memory_order_acquire)) {
        return true;
      }
    }
    return false;
  }

  /// A part of chunk c threw (called in the handler): unless another run of c was first (the
  /// call may be over then, and this run's exception is dropped with its results), remember
  /// the exception, drop the chunks nobody has claimed and count c as committed.
  void fail(std::uint64_t serial, std::size_t c) {
    ChunkState& state = chunk_states_[c];
    if (!win(state, serial)) return;
    record_error();
    cancel_backups(serial);
    state.ran_ns.store(0, std::memory_order_relaxed);
    state.published.store(serial, std::memory_order_release);
    notify_caller();
  }

  void record_error() {
    std::lock_guard lock(error_mutex_);
    if (!error_) error_ = std::current_exception();
  }

  /// The chunks of call `serial` nobody has claimed are marked committed and published.
  void cancel_backups(std::uint64_t serial) {
    claim_the_rest(serial & kIndexMask, [&](std::size_t first, std::size_t last) {
      for (std::size_t c = first; c < last; ++c) {
        ChunkState& state = chunk_states_[c];
        state.ran_ns.store(0, std::memory_order_relaxed);
        state.committed.store(serial, std::memory_order_seq_cst);
        state.published.store(serial, std::memory_order_release);
      }
    });
  }

  /// Counts a prepare of call `generation` in, unless the call is closed (or another call's).
  bool enter_prepare(std::uint64_t generation) {
    std::uint64_t seen = preparing_.load(std::memory_order_acquire);
    while ((seen >> kIndexBits) == generation && (seen & kClosed) == 0) {
      if (preparing_.compare_exchange_weak(seen, seen + 1, std::memory_order_acq_rel,
                                           std::memory_order_acquire)) {
        return true;
      }
    }
    return false;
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
      active_.fetch_add(1, std::memory_order_acq_rel);
      run(gen, worker);
      active_.fetch_sub(1, std::memory_order_acq_rel);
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

  // parallel_for_with_backups: the chunks' states, the backups' prepares in flight
  // (ticket(generation, count), kClosed once the call ends), workers inside a call, and the
  // chunk time its backups wait for.
  static constexpr std::uint64_t kClosed = std::uint64_t{1} << (kIndexBits - 1);
  static constexpr std::int64_t kBackupSlackNs = 20'000;
  static constexpr std::int64_t kBackupAfterMaxNs = 100'000'000;
  std::unique_ptr<ChunkState[]> chunk_states_;
  std::size_t chunk_capacity_ = 0;
  std::atomic<std::uint64_t> preparing_{0};
  std::atomic<int> active_{0};
  // The workers' CPU clocks (a clockid_t, or kNoClock: outside its range; worker 0's is
  // never read); the shortest probe of a runner's CPU time.
  static constexpr std::int64_t kNoClock = std::numeric_limits<std::int64_t>::min();
  static constexpr std::int64_t kProbeMinNs = 500'000;
  static constexpr std::int64_t kSpinNs = 20'000;  // a backup call's pauses, as the join's
  std::vector<std::int64_t> clocks_;
  std::mutex commit_mutex_;  // the caller's sleep in a backup call (wait_for_commit)
  std::condition_variable commit_wake_;
  std::atomic<bool> caller_waiting_{false};
  std::int64_t chunk_ns_ = -1;  // mean chunk time so far (-1: none yet)
  std::int64_t backup_after_ns_ = 1'000'000;
};

}  // namespace amppi
