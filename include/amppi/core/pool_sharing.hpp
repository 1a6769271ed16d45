// When a ThreadPool's calls should run on the caller alone: the pool's threads, sharing the
// machine's cores with other processes, get no more work done than one thread would.
#pragma once

#include <algorithm>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace amppi {

/// The decision behind ThreadPool's "sharing the cores" (see ThreadPool): fed each call's work
/// and wall time, it says whether the next calls run on all the pool's threads or on the caller
/// alone. Pure bookkeeping, with the clock passed in, so that it can be tested on its own.
///
/// Work is measured in units of one thread's work on a core of its own, and a window's rate is
/// its work over its wall time: about the number of threads for a pool with a core each, 1 for
/// the caller alone on its core, less when other processes take the cores. A window is at least
/// `window_calls` calls and `window_ns`. On the pool, a window at a rate below `try_alone_below`
/// starts a trial alone; a trial's window is compared with the other way's last window and the
/// better way stays (alone only if strictly better). Alone, the pool's threads get a trial every
/// `alone_ns`; a trial alone that lost is not repeated for `alone_ns`. After every switch the
/// next `settle_ns` are left out: the kernel's share of the CPU follows a change in the number
/// of running threads only over tens of milliseconds (its load averages).
class PoolSharing {
 public:
  struct Settings {
    int window_calls = 8;
    /// Many of the kernel's time slices (a few ms each): in windows of 16 calls (4 ms) beside
    /// two nice-19 loops, the pendulum's rate read 0.28-0.66 on the pool and 0.33-1.05 alone,
    /// one window to the next.
    std::int64_t window_ns = 100'000'000;
    /// Beside two nice-19 loops, the pendulum's first 0.1 s alone after the pool read 0.35-0.59
    /// where a steady run alone read 0.64.
    std::int64_t settle_ns = 150'000'000;
    /// 0: never alone.
    double try_alone_below = 1.25;
    std::int64_t alone_ns = 2'000'000'000;
  };

  PoolSharing() = default;
  /// Throws std::invalid_argument for window_calls < 1, or a negative or NaN time or
  /// try_alone_below.
  explicit PoolSharing(const Settings& settings) : settings_(settings) {
    if (settings.window_calls < 1 || settings.window_ns < 0 || settings.settle_ns < 0 ||
        settings.alone_ns < 0 || !(settings.try_alone_below >= 0.0)) {
      throw std::invalid_argument(
          "amppi::PoolSharing: window_calls should be at least 1, the times and try_alone_below "
          "at least 0 (window_calls = " +
          std::to_string(settings.window_calls) +
          ", try_alone_below = " + std::to_string(settings.try_alone_below) + ")");
    }
  }

  /// Counts a call that did `work_ns` of work in `wall_ns` of wall time and ended at `now_ns`
  /// (a steady clock); returns alone() for the next call.
  bool count(std::int64_t work_ns, std::int64_t wall_ns, std::int64_t now_ns) {
    if (now_ns < settle_until_ns_) return alone_;
    if (window_calls_ == 0) window_start_ns_ = now_ns - wall_ns;
    window_work_ns_ += std::max<std::int64_t>(work_ns, 0);
    window_wall_ns_ += std::max<std::int64_t>(wall_ns, 1);
    if (++window_calls_ < settings_.window_calls || now_ns - window_start_ns_ < settings_.window_ns) {
      return alone_;
    }
    const double rate = static_cast<double>(window_work_ns_) / static_cast<double>(window_wall_ns_);
    const bool trial = trial_;
    start_window();
    trial_ = false;
    if (!alone_) {
      pool_rate_ = rate;
      if (trial && rate <= alone_rate_) {
        switch_to(true, false, now_ns);  // the pool's threads lost their trial: alone again
      } else if (!trial && rate < settings_.try_alone_below && now_ns >= no_trial_until_ns_) {
        switch_to(true, true, now_ns);
      }
    } else {
      alone_rate_ = rate;
      if (trial && rate <= pool_rate_) {
        switch_to(false, false, now_ns);  // alone lost its trial: not tried again for a while
        no_trial_until_ns_ = now_ns + settings_.alone_ns;
      } else if (!trial && now_ns >= alone_until_ns_) {
        switch_to(false, true, now_ns);
      }
    }
    return alone_;
  }

  /// Whether the next calls run on the caller alone.
  [[nodiscard]] bool alone() const noexcept { return alone_; }
  /// Whether the window being filled is a trial of the way just taken.
  [[nodiscard]] bool trial() const noexcept { return trial_; }
  /// The last windows' rates on the pool and alone (0 before the first).
  [[nodiscard]] double pool_rate() const noexcept { return pool_rate_; }
  [[nodiscard]] double alone_rate() const noexcept { return alone_rate_; }
  [[nodiscard]] const Settings& settings() const noexcept { return settings_; }

 private:
  void start_window() {
    window_calls_ = 0;
    window_work_ns_ = window_wall_ns_ = 0;
  }
  void switch_to(bool alone, bool trial, std::int64_t now_ns) {
    alone_ = alone;
    trial_ = trial;
    if (alone) alone_until_ns_ = now_ns + settings_.alone_ns;
    settle_until_ns_ = now_ns + settings_.settle_ns;
    start_window();
  }

  Settings settings_{};
  bool alone_ = false;
  bool trial_ = false;
  int window_calls_ = 0;
  std::int64_t window_start_ns_ = 0, window_work_ns_ = 0, window_wall_ns_ = 0;
  std::int64_t settle_until_ns_ = 0;     // no window before (a switch just happened)
  std::int64_t alone_until_ns_ = 0;      // alone: when the pool's threads get a trial
  std::int64_t no_trial_until_ns_ = 0;   // no trial alone before (one lost lately)
  double pool_rate_ = 0.0, alone_rate_ = 0.0;
};

}  // namespace amppi
