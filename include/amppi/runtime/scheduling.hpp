// Scheduling priority of the runtime's threads: the controller ahead of the planner and the
// solver's workers, by real-time scheduling where the process may use it, otherwise by a lower
// priority (a higher nice value) for the planner's threads; the system calls behind that, which
// a test may stand in for (SchedulingCalls: the process may not be allowed SCHED_FIFO); the
// threads' names; and the mutex they share.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace amppi::runtime {

/// How Runtime::run_realtime orders its threads (RuntimeConfig::scheduling).
enum class Scheduling {
  /// SCHED_FIFO for the controller thread where the process may use it (the planner thread
  /// and the solver's workers then under SCHED_OTHER, whatever they inherited); otherwise the
  /// planner thread and the solver's workers at RuntimeConfig::planner_nice.
  automatic,
  /// SCHED_FIFO for the controller (the planner's threads under SCHED_OTHER); nothing else if
  /// refused.
  realtime,
  nice,      ///< the planner's threads at planner_nice, the controller as it is
  none,      ///< every thread as it is
};

#if defined(__linux__)
namespace scheduling_detail {
/// The calling thread's kernel id (Linux gives each thread its own nice value).
inline id_t this_thread_id() { return static_cast<id_t>(syscall(SYS_gettid)); }
/// Whether the calling thread's scheduling policy could be read (into `policy`).
inline bool read_this_thread_policy(int& policy) {
  sched_param param{};
  return pthread_getschedparam(pthread_self(), &policy, &param) == 0;
}
inline bool is_realtime_policy(int policy) { return policy == SCHED_FIFO || policy == SCHED_RR; }
}  // namespace scheduling_detail
#endif

/// The nice value of the calling thread (Linux schedules threads, not processes; elsewhere 0).
[[nodiscard]] inline int this_thread_nice() {
#if defined(__linux__)
  errno = 0;
  const int nice = getpriority(PRIO_PROCESS, scheduling_detail::this_thread_id());
  return errno == 0 ? nice : 0;
#else
  return 0;
#endif
}

/// Sets the calling thread's nice value to `nice` if that lowers or keeps its priority (any
/// process may do that; raising it back needs privileges). True when the thread now runs at
/// `nice` or lower priority.
inline bool lower_this_thread_to_nice(int nice) {
#if defined(__linux__)
  if (this_thread_nice() >= nice) return true;
  return setpriority(PRIO_PROCESS, scheduling_detail::this_thread_id(), nice) == 0;
#else
  (void)nice;
  return false;
#endif
}

/// Whether the calling thread runs under a real-time policy (Linux: SCHED_FIFO or SCHED_RR).
[[nodiscard]] inline bool this_thread_is_realtime() {
#if defined(__linux__)
  int policy = 0;
  return scheduling_detail::read_this_thread_policy(policy) &&
         scheduling_detail::is_realtime_policy(policy);
#else
  return false;
#endif
}

/// Puts the calling thread under the normal time-sharing policy (SCHED_OTHER, its nice value
/// kept) if it runs under a real-time one (SCHED_FIFO, SCHED_RR). A thread inherits the policy
/// of the thread that started it, so a thread started by a real-time thread is real-time too:
/// Runtime::run_realtime's planner thread was, as a SCHED_FIFO controller started it, and then
/// ran ahead of every other process until the kernel's real-time throttling
/// (kernel.sched_rt_runtime_us, 95 % of each second by default) stopped it for the rest of each
/// second: beside two busy loops, one plan in ~40 took 3x the median, once a second (load.py).
/// True when the thread now runs under a policy that is not real-time; false when it could not
/// leave it, or its policy could not be read.
inline bool leave_realtime_scheduling() {
#if defined(__linux__)
  int policy = 0;
  if (!scheduling_detail::read_this_thread_policy(policy)) return false;
  if (!scheduling_detail::is_realtime_policy(policy)) return true;
  sched_param normal{};
  normal.sched_priority = 0;
  return pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal) == 0;
#else
  return true;
#endif
}

/// A thread's scheduling policy as the system reports it, to put it back later
/// (enter_realtime_scheduling, restore_thread_policy).
struct ThreadPolicy {
  int policy = 0;    ///< SCHED_OTHER, SCHED_FIFO, ... (Linux's values; 0 elsewhere)
  int priority = 0;  ///< its static priority: 1-99 under SCHED_FIFO or SCHED_RR, else 0
};

/// Puts the calling thread under SCHED_FIFO at `priority` (1-99). True on success, with the
/// policy it had before in `previous` (for restore_thread_policy); false with what the system
/// answered in `why` (EPERM without CAP_SYS_NICE or an RLIMIT_RTPRIO allowance, say). Elsewhere
/// than Linux it always fails.
inline bool enter_realtime_scheduling(int priority, ThreadPolicy& previous, std::string& why) {
#if defined(__linux__)
  sched_param before{};
  if (pthread_getschedparam(pthread_self(), &previous.policy, &before) != 0) {
    why = "pthread_getschedparam failed";
    return false;
  }
  previous.priority = before.sched_priority;
  sched_param wanted{};
  wanted.sched_priority = priority;
  const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &wanted);
  if (error != 0) {
    why = std::strerror(error);
    return false;
  }
  return true;
#else
  (void)priority;
  (void)previous;
  why = "real-time scheduling is only implemented on Linux";
  return false;
#endif
}

/// Puts the calling thread back under `previous` (from enter_realtime_scheduling).
inline void restore_thread_policy(const ThreadPolicy& previous) {
#if defined(__linux__)
  sched_param param{};
  param.sched_priority = previous.priority;
  pthread_setschedparam(pthread_self(), previous.policy, &param);
#else
  (void)previous;
#endif
}

/// The system calls by which Runtime::run_realtime orders its threads
/// (RuntimeConfig::scheduling_calls), each acting on the calling thread: by default the
/// functions above. They can be replaced so that what the runtime decides - the controller
/// thread asks for SCHED_FIFO and gets its policy back after the run, the planner's threads
/// leave the policy they inherited or lower their priority - is checked with stand-ins where
/// the process may not use SCHED_FIFO (an unprivileged container refuses it, and the system
/// calls alone then show nothing). Plain function pointers, so that a RuntimeConfig stays cheap
/// to copy; a stand-in keeps whatever state it needs itself (a thread-local policy, say).
struct SchedulingCalls {
  /// SCHED_FIFO for the calling thread (enter_realtime_scheduling).
  bool (*enter_realtime)(int priority, ThreadPolicy& previous,
                         std::string& why) = &enter_realtime_scheduling;
  /// The calling thread's policy put back (restore_thread_policy).
  void (*restore)(const ThreadPolicy& previous) = &restore_thread_policy;
  /// The calling thread out of a real-time policy (leave_realtime_scheduling).
  bool (*leave_realtime)() = &leave_realtime_scheduling;
  /// The calling thread's nice value (this_thread_nice).
  int (*nice)() = &this_thread_nice;
  /// The calling thread lowered to a nice value (lower_this_thread_to_nice).
  bool (*lower_to_nice)(int nice) = &lower_this_thread_to_nice;
};

/// The calling thread under SCHED_FIFO at `priority` (1-99), remembering how to undo it. On
/// success `active()` is true and the destructor restores the thread's previous policy; on
/// failure `why()` says what the system answered (see enter_realtime_scheduling). `calls` are
/// the system's own unless a test stands in for them (SchedulingCalls).
class RealtimeThread {
 public:
  /// Tries SCHED_FIFO at `priority` for the calling thread.
  explicit RealtimeThread(int priority, const SchedulingCalls& calls = {})
      : restore_(calls.restore) {
    active_ = calls.enter_realtime(priority, previous_, why_);
    if (active_) why_.clear();
  }
  RealtimeThread(const RealtimeThread&) = delete;
  RealtimeThread& operator=(const RealtimeThread&) = delete;
  ~RealtimeThread() {
    if (active_) restore_(previous_);
  }
  /// Whether the thread now runs under SCHED_FIFO.
  [[nodiscard]] bool active() const noexcept { return active_; }
  /// Why it does not (empty when it does).
  [[nodiscard]] const std::string& why() const noexcept { return why_; }

 private:
  void (*restore_)(const ThreadPolicy&);
  ThreadPolicy previous_;
  bool active_ = false;
  std::string why_;
};

/// Names the calling thread as `ps -L`, `top -H` and debuggers show it (Linux: at most 15
/// characters, a longer name is cut; elsewhere nothing).
inline void name_this_thread(const std::string& name) {
#if defined(__linux__)
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
#else
  (void)name;
#endif
}

/// Whether the kernel's autogroup scheduling is on (Linux, kernel.sched_autogroup_enabled): then
/// every session (a terminal, a service) is a group with an equal share of the CPU whatever the
/// nice values inside it, so jobs "at nice 19" started from other sessions compete with the
/// planner as if they were at nice 0. Measured: the door example beside one busy loop at nice
/// 0 and two at nice 19, each in a session of its own, got 12.9 s of CPU in 25.7 s and 32 % of
/// its controller periods overran; with the same loops in its own session, 28.2 s and 4 %.
/// Remedies: SCHED_FIFO for the controller (RuntimeConfig::scheduling), background jobs in one
/// session, their group's nice (`echo 19 > /proc/PID/autogroup`), or autogroup off.
[[nodiscard]] inline bool autogroup_enabled() {
#if defined(__linux__)
  FILE* f = std::fopen("/proc/sys/kernel/sched_autogroup_enabled", "r");
  if (!f) return false;
  int on = 0;
  const bool read = std::fscanf(f, "%d", &on) == 1;
  std::fclose(f);
  return read && on != 0;
#else
  return false;
#endif
}

/// A mutex with priority inheritance (Linux: PTHREAD_PRIO_INHERIT; elsewhere a std::mutex):
/// while a real-time controller thread waits for it, the planner thread holding it runs at the
/// controller's priority, so another process that took the planner's core cannot keep the
/// controller waiting longer than the planner's copy takes. Measured: beside a compiler job,
/// a SCHED_FIFO controller sharing a plain std::mutex with the planner lost 8-12 ms every half
/// second (the planner preempted inside its copy). Lockable, for std::lock_guard.
class SharedMutex {
 public:
  SharedMutex() {
#if defined(__linux__)
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    const int error = pthread_mutex_init(&mutex_, &attr);
    pthread_mutexattr_destroy(&attr);
    if (error != 0) {
      throw std::runtime_error("amppi::runtime::SharedMutex: pthread_mutex_init failed");
    }
#endif
  }
  SharedMutex(const SharedMutex&) = delete;
  SharedMutex& operator=(const SharedMutex&) = delete;
  ~SharedMutex() {
#if defined(__linux__)
    pthread_mutex_destroy(&mutex_);
#endif
  }
  /// Blocks until the mutex is this thread's.
  void lock() {
#if defined(__linux__)
    if (pthread_mutex_lock(&mutex_) != 0) {
      throw std::runtime_error("amppi::runtime::SharedMutex: pthread_mutex_lock failed");
    }
#else
    mutex_.lock();
#endif
  }
  /// Takes the mutex if it is free.
  bool try_lock() {
#if defined(__linux__)
    return pthread_mutex_trylock(&mutex_) == 0;
#else
    return mutex_.try_lock();
#endif
  }
  /// Releases it.
  void unlock() {
#if defined(__linux__)
    pthread_mutex_unlock(&mutex_);
#else
    mutex_.unlock();
#endif
  }

 private:
#if defined(__linux__)
  pthread_mutex_t mutex_;
#else
  std::mutex mutex_;
#endif
};

}  // namespace amppi::runtime
