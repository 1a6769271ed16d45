// The planning-and-control runtime of section IV (Fig. 2, Fig. 3): a planner that optimizes
// continuously, releases at r_r with the hold window, an impedance controller at r_c, the mode
// machine, and a plant; on a simulated clock (deterministic) or in real time (threads).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "amppi/control/impedance.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/runtime/mode_machine.hpp"
#include "amppi/runtime/planner.hpp"
#include "amppi/runtime/plant.hpp"
#include "amppi/runtime/scheduling.hpp"
#include "amppi/runtime/timing.hpp"

namespace amppi::runtime {

/// A force on the end-effector over [start, end), in F_W (the paper's stick, Fig. 8).
struct Disturbance {
  double start = 0.0;                               ///< Onset [s].
  double end = 0.0;                                 ///< End, exclusive [s].
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  ///< Force in F_W [N].
};

/// How long an optimization takes on the simulated clock.
enum class Latency {
  fixed,     ///< always RuntimeConfig::fixed_latency (reproducible to the bit)
  measured,  ///< the update's measured wall-clock time times latency_scale
};

/// Settings of a Runtime run: rates, latency model, estimate noise, disturbances.
struct RuntimeConfig {
  /// Release, controller and plant rates.
  Rates rates;
  double duration = 10.0;  ///< [s] of simulated or real time
  /// How long an optimization takes on the simulated clock; Latency::fixed also makes the
  /// expected latency fixed_latency when a plan's release is chosen.
  Latency latency = Latency::fixed;
  double fixed_latency = 0.05;  ///< [s], for Latency::fixed
  double latency_scale = 1.0;   ///< for Latency::measured (e.g. 2: a computer half as fast)
  /// The release a plan is held for is the first one at least this factor times the largest of
  /// the last few latencies ahead (the fixed latency itself with Latency::fixed).
  double latency_margin = 1.25;
  /// Standard deviations of the state-estimate noise: position [m], attitude [rad], linear
  /// and angular velocity [m/s, rad/s]. The planner and controller see the noisy estimate.
  double position_noise = 0.0;
  double attitude_noise = 0.0;  ///< [rad], a rotation vector in F_B: R_B Exp(noise).
  double velocity_noise = 0.0;  ///< [m/s] on v and [rad/s] on omega, both in F_B.
  /// Seed of the estimate noise.
  std::uint64_t noise_seed = 1;
  /// The estimator's filter on the noisy pose and twist (not in the paper): each controller
  /// period the velocity estimates (linear in F_W, angular in F_B) follow the measured ones
  /// with time constant estimate_filter_time_constant [s], and the pose estimate is the last
  /// one moved on by those velocities, then the same share of the way to the measured pose
  /// (on SO(3) for the attitude; no lag at a steady velocity). 0: the controller and the
  /// planner see the raw measurement.
  double estimate_filter_time_constant = 0.0;
  /// Weight estimation (not in the paper): while the mode is Mode::approach (free flight,
  /// before any contact) the controller integrates the vertical tracking error z - z_r into a
  /// force along z_W, gain weight_estimation_gain [N/(m s)], clamped to +-weight_estimation_limit
  /// [N], and keeps that force from then on. A plant heavier or lighter than the planner's model
  /// (a payload, another battery) then no longer hangs below or floats above its reference:
  /// 0.33 kg of mismatch is 3.2 N, which Table I's 15 N/m stiffness turns into 21 cm. The
  /// planner's model does not simulate it: it makes the plant behave like the model. 0: off,
  /// eq. (10) as the paper writes it.
  double weight_estimation_gain = 0.0;
  double weight_estimation_limit = 0.0;  ///< [N], for either estimate
  /// Weight estimation from the vertical momentum instead (not in the paper): while the mode is
  /// Mode::approach, a first-order momentum observer of bandwidth weight_observer_bandwidth
  /// [1/s] estimates the vertical force the controller's model does not know,
  /// f' = K_o (f_true - f), from m v_z and the vertical forces the controller applied (its
  /// command and m g, with the controller's model m), and the controller cancels it (clamped to
  /// +-weight_estimation_limit), keeping the last estimate after the approach. Unlike the
  /// integral of z - z_r, its speed does not depend on the impedance: the integral must stay
  /// under D_v K_v / m = 17 N/(m s) with Table I's gains to be stable, which takes seconds to
  /// take out a 4 N offset; the observer takes 1 / K_o. 0: off. At most one of this and
  /// weight_estimation_gain may be set.
  double weight_observer_bandwidth = 0.0;
  /// Forces on the end-effector; overlapping ones add up.
  std::vector<Disturbance> disturbances;
  bool stop_when_done = true;  ///< end the run when the mode machine reaches Mode::done
  /// Polled once per controller period, after it ran: true ends the run there, as the end of
  /// its duration would (RunSummary::stopped says so), so that what was recorded is whole.
  /// For a request from outside the loop, such as a signal handler's flag (the examples stop
  /// on SIGINT and SIGTERM this way); empty: the run ends only by its duration or its modes.
  std::function<bool()> stop_requested;
  /// Simulated clock: if set, the latency of plan `sequence` is latency_function(sequence,
  /// measured seconds), whatever `latency` says (to stage a late optimization, say).
  std::function<double(std::uint64_t sequence, double measured_seconds)> latency_function;
  /// Real time: how the controller thread is put ahead of the planner's (RunSummary::scheduling
  /// says what was obtained). The solver's workers keep a lower priority after the run: raising
  /// it back needs privileges.
  Scheduling scheduling = Scheduling::automatic;
  int realtime_priority = 50;  ///< SCHED_FIFO priority of the controller thread, 1-99
  /// Nice value added for the planner thread and the solver's workers when they make way
  /// (0-19, capped at 19). At +10 a thread gets about a tenth of the CPU time of a thread at
  /// the controller's nice value that it competes with.
  int planner_nice = 10;
  /// Real time: the system calls that carry out `scheduling` (the system's own by default). A
  /// test replaces them to check what the runtime asks of which thread where the process may
  /// not use SCHED_FIFO (see SchedulingCalls).
  SchedulingCalls scheduling_calls;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    rates.validate();
    check(std::isfinite(duration) && duration > 0.0, "duration", duration, "finite and > 0");
    // The clock counts plant ticks in 64 bits, converted through doubles: beyond 2^53 ticks
    // (2.9e5 years at 1 kHz) the count would be inexact, and past 2^63 it wraps.
    const double max_ticks = 9007199254740992.0;  // 2^53
    if (!(duration * rates.plant <= max_ticks)) {
      std::ostringstream expected;
      expected << "at most 2^53 plant ticks, " << max_ticks / rates.plant << " s at "
               << rates.plant << " Hz";
      check(false, "duration", duration, expected.str());
    }
    check(std::isfinite(fixed_latency) && fixed_latency > 0.0, "fixed_latency", fixed_latency,
          "finite and > 0");
    check(std::isfinite(latency_scale) && latency_scale > 0.0, "latency_scale", latency_scale,
          "finite and > 0");
    check(std::isfinite(latency_margin) && latency_margin >= 1.0, "latency_margin",
          latency_margin, "finite and >= 1");
    for (double v : {position_noise, attitude_noise, velocity_noise}) {
      check(std::isfinite(v) && v >= 0.0, "estimate noise", v, "finite and >= 0");
    }
    check(std::isfinite(estimate_filter_time_constant) && estimate_filter_time_constant >= 0.0,
          "estimate_filter_time_constant", estimate_filter_time_constant, "finite and >= 0");
    check(std::isfinite(weight_estimation_gain) && weight_estimation_gain >= 0.0,
          "weight_estimation_gain", weight_estimation_gain, "finite and >= 0");
    check(std::isfinite(weight_estimation_limit) && weight_estimation_limit >= 0.0,
          "weight_estimation_limit", weight_estimation_limit, "finite and >= 0");
    check(std::isfinite(weight_observer_bandwidth) && weight_observer_bandwidth >= 0.0,
          "weight_observer_bandwidth", weight_observer_bandwidth, "finite and >= 0");
    check(!(weight_observer_bandwidth > 0.0 && weight_estimation_gain > 0.0),
          "weight_observer_bandwidth", weight_observer_bandwidth,
          "0 while weight_estimation_gain is set (one weight estimate at a time)");
    check(realtime_priority >= 1 && realtime_priority <= 99, "realtime_priority",
          realtime_priority, "in [1, 99]");
    check(planner_nice >= 0 && planner_nice <= 19, "planner_nice", planner_nice, "in [0, 19]");
    const SchedulingCalls& calls = scheduling_calls;
    if (!calls.enter_realtime || !calls.restore || !calls.leave_realtime || !calls.nice ||
        !calls.lower_to_nice) {
      throw std::invalid_argument(
          "amppi::runtime::RuntimeConfig: scheduling_calls has a null function");
    }
    for (const auto& d : disturbances) {
      check(std::isfinite(d.start) && std::isfinite(d.end) && d.end > d.start,
            "disturbances.end", d.end, "finite and after its start");
      if (!d.force.allFinite()) {
        throw std::invalid_argument("amppi::runtime::RuntimeConfig: disturbances.force is not finite");
      }
    }
  }

 private:
  static void check(bool ok, const std::string& field, double v, const std::string& expected) {
    if (ok) return;
    std::ostringstream s;
    s << "amppi::runtime::RuntimeConfig: " << field << " = " << v << " (it should be "
      << expected << ")";
    throw std::invalid_argument(s.str());
  }
};

/// What became of a plan.
enum class PlanOutcome {
  released,    ///< handed to the controller at its release time
  superseded,  ///< a newer plan for the same release was ready in time
  late,        ///< ready after its release time: discarded, the controller kept the last one
  /// discarded unreleased, the controller kept the last one: its cost was not finite (every
  /// rollout broke down, e.g. a dt the model cannot integrate) or its horizon ends before the
  /// release after the one it was held for
  rejected,
};

/// A finished plan and what became of it (Runtime::on_plan).
struct PlanRecord {
  std::uint64_t sequence = 0;         ///< Plan::sequence, 1 for the first update
  double start_time = 0.0;            ///< t0 of the update
  double ready_time = 0.0;            ///< when it was available (start + latency)
  double release_time = 0.0;          ///< the release it was held for
  double optimization_seconds = 0.0;  ///< measured wall-clock time of the update
  double cost = 0.0;                  ///< cost of the optimal rollout
  /// Released, superseded or late.
  PlanOutcome outcome = PlanOutcome::released;
};

/// A plan handed to the controller (Runtime::on_release).
struct ReleaseRecord {
  double time = 0.0;           ///< release time [s]
  std::uint64_t sequence = 0;  ///< the plan released
  /// Jump of the reference at the release: |r_r,new - r_r,old| [m] and the angle between the
  /// attitudes [rad]. Zero up to rounding when the hold window did its job.
  double position_jump = 0.0;
  double attitude_jump = 0.0;  ///< angle between the attitudes [rad], as above
};

/// One controller period.
template <class State>
struct TickRecord {
  /// Time of the period [s].
  double time = 0.0;
  /// The mode after this period's mode-machine update.
  Mode mode = Mode::approach;
  const State& estimate;             ///< what the controller and planner see (noisy)
  const ReferenceState& reference;   ///< x_r the controller tracks now
  const Vector6d& wrench;            ///< w_c, F_B
  /// Whether a disturbance acted over the last plant tick.
  bool disturbed = false;
  /// The disturbance force of the last plant tick, F_W [N] (zero when none acted).
  Eigen::Vector3d disturbance = Eigen::Vector3d::Zero();
};

/// Counts and extremes of a whole run (Runtime::simulate, Runtime::run_realtime).
struct RunSummary {
  /// Time of the last controller period [s].
  double end_time = 0.0;
  /// Plans whose optimization finished.
  int plans = 0;
  /// Plans released to the controller.
  int released = 0;
  /// Plans replaced by a newer plan for the same release.
  int superseded = 0;
  /// Plans ready after their release time, discarded.
  int late = 0;
  /// Plans discarded because their cost was not finite or their horizon too short (see
  /// PlanOutcome::rejected).
  int rejected = 0;
  std::vector<double> release_times;        ///< times trajectories were released
  std::vector<double> optimization_seconds; ///< per plan, measured
  double max_position_jump = 0.0;           ///< largest reference jump at a release [m]
  double max_attitude_jump = 0.0;           ///< [rad]
  /// Real time: controller periods due over the run.
  int control_periods = 0;
  /// Real time: controller periods that started more than half a period late (skipped ones
  /// included).
  int control_overruns = 0;
  /// Real time: controller periods not run because the next one was already due (after a
  /// stall the controller runs the newest period, holding its wrench over the ones it missed,
  /// instead of replaying them back to back). At most a second's worth in a row is skipped.
  int control_skipped = 0;
  /// Real time: the scheduling obtained (RuntimeConfig::scheduling), e.g. "controller
  /// SCHED_FIFO 50" or "planner threads at nice +10 (SCHED_FIFO: Operation not permitted)".
  std::string scheduling;
  /// The run was ended early by RuntimeConfig::stop_requested, after the period at end_time.
  bool stopped = false;
};

/// The cascade of Fig. 2 over a planner model M (whose state holds x_r), a cost C, and a plant
/// P. Per controller period: the state estimate (the plant's, with optional noise) gets the
/// current reference x_r(t) sampled from the released trajectory; the mode machine may switch
/// mode and the planner gets the cost for it (cost scheduling, section IV-E); eq. (10) gives
/// w_c, held over the period. The planner starts an update whenever it
/// is free, on its dt grid, from the newest estimate, holding the inputs until the release its
/// result is meant for (the first release at least latency_margin times the expected latency
/// ahead). A plan ready by its release is handed to the controller then; a plan ready too late
/// is dropped, the controller keeps the last trajectory, and the planner's warm start is rewound
/// to what the controller executes, so that the next hold window is right again.
template <ReferenceModel M, class C, Plant<typename M::State> P>
class Runtime {
 public:
  using State = typename M::State;  ///< The planner model's state.
  /// The cost for the planner in `mode` at time t, given the estimate: references that move
  /// (a valve's advancing o*) or switch on the state (alternating o* once reached) live here.
  /// Called in every controller period, after the mode machine.
  using CostForMode = std::function<C(Mode mode, double t, const State& estimate)>;

  /// Called every controller period; the record's references are valid during the call only.
  std::function<void(const TickRecord<State>&)> on_tick;
  /// Called when a plan is released, superseded or found late.
  std::function<void(const PlanRecord&)> on_plan;
  /// Called at every release, after on_plan.
  std::function<void(const ReleaseRecord&)> on_release;

  /// Throws std::invalid_argument for a bad configuration, a planner dt that is not a whole
  /// number of plant ticks or is longer than the release period, or (Latency::fixed) a latency
  /// whose plans could not cover their release: latency_margin x fixed_latency plus two release
  /// periods must fit in the planner's horizon steps x dt.
  Runtime(Planner<M, C>& planner, P& plant, const ImpedanceController& controller,
          ModeMachine<State>& modes, CostForMode cost_for_mode, RuntimeConfig config)
      : planner_(planner),
        plant_(plant),
        controller_(controller),
        modes_(modes),
        cost_for_mode_(std::move(cost_for_mode)),
        config_((config.validate(), std::move(config))),
        grid_ticks_(config_.rates.ticks_in(planner.dt(), "planner dt")),
        noise_(config_.noise_seed) {
    if (!cost_for_mode_) {
      throw std::invalid_argument("amppi::runtime::Runtime: cost_for_mode is empty");
    }
    // The planner starts on its dt grid and holds its inputs until a release: a step longer
    // than a release period could not start between two releases.
    if (!(planner.dt() <= 1.0 / config_.rates.release + 1e-12)) {
      std::ostringstream m;
      m << "amppi::runtime::Runtime: planner dt = " << planner.dt()
        << " s (it should be at most the release period, " << 1.0 / config_.rates.release
        << " s)";
      throw std::invalid_argument(m.str());
    }
    const double needed =
        config_.latency_margin * config_.fixed_latency + 2.0 / config_.rates.release;
    if (config_.latency == Latency::fixed && needed > horizon() + 1e-9) {
      std::ostringstream m;
      m << "amppi::runtime::Runtime: fixed_latency = " << config_.fixed_latency
        << " (it should leave room in the planner's horizon of " << horizon()
        << " s: latency_margin x fixed_latency + 2 release periods = " << needed
        << " s; a plan must last from its start to the release after the one it is held for)";
      throw std::invalid_argument(m.str());
    }
  }

  /// The whole run on the simulated clock: deterministic for Latency::fixed.
  RunSummary simulate() {
    start_run();
    const Rates& rates = config_.rates;
    const double h = rates.tick();
    const std::int64_t control = rates.controller_ticks();
    const std::int64_t release = rates.release_ticks();
    const auto end = static_cast<std::int64_t>(std::llround(config_.duration * rates.plant));
    std::int64_t planner_free = 0;
    std::optional<Plan<M>> in_flight;
    std::int64_t in_flight_ready = 0;
    for (std::int64_t tick = 0; tick <= end; ++tick) {
      const double t = static_cast<double>(tick) * h;
      if (in_flight && in_flight_ready <= tick) {
        if (auto back = finish(std::move(*in_flight), t)) {
          planner_.rewind(back->start_time, back->inputs);
        }
        in_flight.reset();
        deliver_plan_records();
      }
      if (tick % release == 0) release_at(t);
      if (tick % control == 0) {
        if (!control_period(t)) break;
      }
      if (!in_flight && tick >= planner_free && tick % grid_ticks_ == 0) {
        const double predicted = predicted_latency();
        const double target = next_release_at_or_after(t + predicted, t);
        Plan<M> plan = planner_.plan(measured_state(t), t, target);
        const double latency =
            config_.latency_function
                ? config_.latency_function(plan.sequence, plan.optimization_seconds)
            : config_.latency == Latency::fixed
                ? config_.fixed_latency
                : config_.latency_scale * plan.optimization_seconds;
        if (!(std::isfinite(latency) && latency > 0.0)) {
          throw std::invalid_argument("amppi::runtime: the latency of plan " +
                                      std::to_string(plan.sequence) + " is not positive");
        }
        remember_latency(latency);
        in_flight_ready =
            tick + std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(latency / h - 1e-9)));
        planner_free = in_flight_ready;
        in_flight = std::move(plan);
      }
      apply_disturbance(t);
      plant_.step(wrench_, h);
    }
    summary_.end_time = last_time_;
    return summary_;
  }

  /// The whole run in real time: the planner on its own thread, the controller and the plant
  /// paced by the wall clock in the calling thread. An exception on either thread (the cost,
  /// the model, a callback) stops the run: the planner thread is joined, the plant is left as
  /// its last step left it, and the exception is rethrown here (the controller thread's first,
  /// else the planner's).
  RunSummary run_realtime() {
    start_run();
    using Clock = std::chrono::steady_clock;
    const Rates& rates = config_.rates;
    const double h = rates.tick();
    const std::int64_t control = rates.controller_ticks();
    const std::int64_t release = rates.release_ticks();
    const auto end = static_cast<std::int64_t>(std::llround(config_.duration * rates.plant));
    const auto max_skipped_in_a_row = static_cast<int>(std::ceil(rates.controller));  // 1 s
    // The controller ahead of the planner (RuntimeConfig::scheduling); the calling thread's
    // policy is restored when `realtime` goes out of scope.
    const Scheduling wanted = config_.scheduling;
    const SchedulingCalls calls = config_.scheduling_calls;
    std::optional<RealtimeThread> realtime;
    if (wanted == Scheduling::automatic || wanted == Scheduling::realtime) {
      realtime.emplace(config_.realtime_priority, calls);
    }
    const bool controller_realtime = realtime && realtime->active();
    const bool lower_planner =
        wanted == Scheduling::nice || (wanted == Scheduling::automatic && !controller_realtime);
    const int planner_nice = std::min(19, calls.nice() + config_.planner_nice);
    summary_.scheduling = describe_scheduling(realtime ? &*realtime : nullptr, lower_planner);
    const auto start = Clock::now();
    const auto now = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
    std::atomic<bool> running{true};
    std::atomic<bool> planner_failed{false};
    std::exception_ptr planner_error;  // written by the planner thread, read after the join
    std::thread planner_thread([&] {
      name_this_thread("amppi-planner");
      try {
        // Below a real-time controller, the planner's threads leave the policy this thread
        // inherited from it (as did the solver's, if the solver was made on a real-time
        // thread), sharing the CPU with other processes; without one, they lower themselves.
        if (controller_realtime || lower_planner) {
          std::atomic<bool> all_done{true};
          planner_.solver().for_each_thread([&](int) {
            const bool done = controller_realtime ? calls.leave_realtime()
                                                  : calls.lower_to_nice(planner_nice);
            if (!done) all_done = false;
          });
          if (!all_done) {
            std::lock_guard lock(mutex_);
            summary_.scheduling += controller_realtime
                                       ? " (not every planner thread could leave SCHED_FIFO)"
                                       : " (not every thread could be lowered)";
          }
        }
        const double dt = planner_.dt();
        while (running.load()) {
          // The controller's lock is held for copies only, so it never waits long.
          State x0 = [&] {
            std::lock_guard lock(mutex_);
            return latest_estimate_;
          }();
          const double wall = now();
          const double t0 = std::floor(wall / dt) * dt;
          {
            // The reference at the grid time t0, from what the controller executes there.
            std::lock_guard lock(mutex_);
            x0.reference = reference_at(t0);
          }
          const double target = next_release_at_or_after(wall + predicted_latency(), wall);
          Plan<M> plan = planner_.plan(x0, t0, target);
          remember_latency(plan.optimization_seconds);
          std::optional<WarmStart> back;
          {
            std::lock_guard lock(mutex_);
            back = finish(std::move(plan), now());  // the plan moved in, its records queued
          }
          if (back) planner_.rewind(back->start_time, back->inputs);
        }
      } catch (...) {
        planner_error = std::current_exception();
        planner_failed = true;
      }
    });
    std::exception_ptr control_error;
    try {
      int skipped_in_a_row = 0;
      for (std::int64_t tick = 0; tick <= end && !planner_failed.load(); ++tick) {
        std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(tick * h)));
        const double t = static_cast<double>(tick) * h;
        bool keep_going = true;
        {
          std::lock_guard lock(mutex_);
          deliver_plan_records();
          if (tick % release == 0) release_at(t);
          if (tick % control == 0) {
            ++summary_.control_periods;
            const double lateness = now() - t;
            if (lateness > 0.5 / rates.controller) ++summary_.control_overruns;
            // A whole period behind, the next period is due already: this one is skipped and
            // the wrench held, as a real controller's missed period leaves the robot.
            if (lateness >= 1.0 / rates.controller && skipped_in_a_row < max_skipped_in_a_row) {
              ++summary_.control_skipped;
              ++skipped_in_a_row;
            } else {
              skipped_in_a_row = 0;
              keep_going = control_period(t);
              latest_estimate_ = estimate_;
            }
          }
        }
        if (!keep_going) break;
        apply_disturbance(t);
        plant_.step(wrench_, h);
      }
    } catch (...) {
      control_error = std::current_exception();
    }
    running = false;
    planner_thread.join();
    try {
      std::lock_guard lock(mutex_);
      deliver_plan_records();
    } catch (...) {
      if (!control_error) control_error = std::current_exception();
    }
    if (control_error) std::rethrow_exception(control_error);
    if (planner_error) std::rethrow_exception(planner_error);
    summary_.end_time = last_time_;
    return summary_;
  }

  /// The configuration, as validated at construction.
  [[nodiscard]] const RuntimeConfig& config() const noexcept { return config_; }
  /// The trajectory the controller executes now.
  [[nodiscard]] const Plan<M>& executing() const noexcept { return executing_; }

 private:
  void start_run() {
    // Every run's clock starts at 0: the planner's warm start from an earlier run (or one an
    // exception ended) would be in its future.
    planner_.solver().reset();
    summary_ = {};
    plan_records_.clear();
    waiting_.clear();
    recent_latencies_.clear();
    executing_ = Plan<M>{};
    // Before the first release the controller holds the pose the AM starts in.
    ReferenceState hold;
    hold.position = plant_.body().position;
    hold.attitude = plant_.body().attitude;
    executing_.trajectory.push_back(0.0, hold);
    wrench_.setZero();
    weight_correction_ = 0.0;
    observer_started_ = false;
    applied_vertical_force_ = 0.0;
    filter_started_ = false;
    estimate_ = plant_.estimate();
    estimate_.reference = hold;
    latest_estimate_ = estimate_;
    planner_.set_cost(cost_for_mode_(modes_.mode(), 0.0, estimate_));
  }

  /// The reference x_r(t): the waiting plans are not released yet, so the executing one.
  [[nodiscard]] ReferenceState reference_at(double t) const { return executing_.trajectory.sample(t); }

  /// The state estimate at t with its reference, noise added (once per controller period).
  State measured_state(double t) {
    State x = plant_.estimate();
    add_noise(x.body);
    filter(x.body);
    x.reference = reference_at(t);
    return x;
  }

  /// RuntimeConfig::estimate_filter_time_constant's filter, in place.
  void filter(RigidBodyState& body) {
    if (!(config_.estimate_filter_time_constant > 0.0)) return;
    const Eigen::Vector3d velocity = body.attitude * body.linear_velocity;  // F_W
    if (!filter_started_) {
      filtered_position_ = body.position;
      filtered_velocity_ = velocity;
      filtered_attitude_ = body.attitude;
      filtered_angular_velocity_ = body.angular_velocity;
      filter_started_ = true;
      return;
    }
    const double h = 1.0 / config_.rates.controller;
    const double share = h / (config_.estimate_filter_time_constant + h);
    filtered_velocity_ += share * (velocity - filtered_velocity_);
    filtered_angular_velocity_ += share * (body.angular_velocity - filtered_angular_velocity_);
    const Eigen::Vector3d predicted = filtered_position_ + h * filtered_velocity_;
    filtered_position_ = predicted + share * (body.position - predicted);
    const Eigen::Matrix3d turned = filtered_attitude_ * so3::exp(h * filtered_angular_velocity_);
    filtered_attitude_ = turned * so3::exp(share * so3::log(turned.transpose() * body.attitude));
    body.position = filtered_position_;
    body.attitude = filtered_attitude_;
    body.linear_velocity = body.attitude.transpose() * filtered_velocity_;
    body.angular_velocity = filtered_angular_velocity_;
  }

  void add_noise(RigidBodyState& body) {
    if (config_.position_noise > 0.0 || config_.attitude_noise > 0.0 ||
        config_.velocity_noise > 0.0) {
      std::normal_distribution<double> n(0.0, 1.0);
      const auto draw = [&] { return Eigen::Vector3d(n(noise_), n(noise_), n(noise_)); };
      body.position += config_.position_noise * draw();
      body.attitude = body.attitude * so3::exp(config_.attitude_noise * draw());
      body.linear_velocity += config_.velocity_noise * draw();
      body.angular_velocity += config_.velocity_noise * draw();
    }
  }

  /// One controller period at t; false when the run should stop.
  bool control_period(double t) {
    last_time_ = t;
    estimate_ = measured_state(t);
    modes_.update(estimate_, t);
    planner_.set_cost(cost_for_mode_(modes_.mode(), t, estimate_));
    wrench_ = controller_.wrench(estimate_.body, estimate_.reference);
    if (config_.weight_estimation_gain > 0.0) {
      if (modes_.mode() == Mode::approach) {
        const double error = estimate_.body.position.z() - estimate_.reference.position.z();
        weight_correction_ = std::clamp(
            weight_correction_ - config_.weight_estimation_gain * error / config_.rates.controller,
            -config_.weight_estimation_limit, config_.weight_estimation_limit);
      }
    } else if (config_.weight_observer_bandwidth > 0.0 && modes_.mode() == Mode::approach) {
      observe_weight();
    }
    if (weight_correction_ != 0.0) {
      wrench_.template head<3>() +=
          estimate_.body.attitude.transpose() * Eigen::Vector3d(0.0, 0.0, weight_correction_);
      wrench_ = controller_.saturate(wrench_);  // the platform's bounds hold for the sum too
    }
    applied_vertical_force_ = (estimate_.body.attitude * wrench_.template head<3>()).z();
    if (on_tick) {
      on_tick(TickRecord<State>{t, modes_.mode(), estimate_, estimate_.reference, wrench_,
                                disturbed_, disturbance_});
    }
    if (config_.stop_requested && config_.stop_requested()) {
      summary_.stopped = true;
      return false;
    }
    return !(config_.stop_when_done && modes_.mode() == Mode::done);
  }

  /// RuntimeConfig::weight_observer_bandwidth's momentum observer, one controller period: the
  /// residual r = K_o (p - p_0 - integral of (f_applied - m g + r) dt), p = m v_z, estimates the
  /// vertical force the model lacks; the correction cancels it.
  void observe_weight() {
    const RigidBodyParams& body = controller_.body().params();
    const double momentum =
        body.mass * (estimate_.body.attitude * estimate_.body.linear_velocity).z();
    if (!observer_started_) {
      observer_started_ = true;
      observer_start_momentum_ = momentum;
      observer_integral_ = 0.0;
      observer_residual_ = 0.0;
    } else {
      const double dt = 1.0 / config_.rates.controller;
      observer_integral_ +=
          (applied_vertical_force_ - body.mass * body.gravity + observer_residual_) * dt;
      observer_residual_ = config_.weight_observer_bandwidth *
                           (momentum - observer_start_momentum_ - observer_integral_);
    }
    weight_correction_ = std::clamp(-observer_residual_, -config_.weight_estimation_limit,
                                    config_.weight_estimation_limit);
  }

  /// What the planner's warm start goes back to after a discarded plan (Planner::rewind).
  struct WarmStart {
    double start_time = 0.0;
    std::vector<typename M::Input> inputs;
  };

  /// A plan became available at `ready`: it waits for its release, or is late. The records for
  /// on_plan are queued (deliver_plan_records), so that every callback runs on the controller's
  /// thread; a discarded plan returns the warm start the planner must go back to.
  std::optional<WarmStart> finish(Plan<M>&& plan, double ready) {
    plan.ready_time = ready;
    ++summary_.plans;
    summary_.optimization_seconds.push_back(plan.optimization_seconds);
    PlanRecord record{plan.sequence, plan.start_time, ready, plan.release_time,
                      plan.optimization_seconds, plan.cost, PlanOutcome::released};
    const bool late = plan.release_time + 1e-9 < ready;
    // A plan must be usable until the release after its own, when the next one takes over.
    const bool too_short =
        plan.release_time + 1.0 / config_.rates.release > plan.start_time + horizon() + 1e-9;
    if (late || too_short || !std::isfinite(plan.cost)) {
      record.outcome = late ? PlanOutcome::late : PlanOutcome::rejected;
      ++(late ? summary_.late : summary_.rejected);
      // The controller goes on with the last trajectory; so must the planner's warm start.
      const Plan<M>& kept = waiting_.empty() ? executing_ : waiting_.back();
      plan_records_.push_back(record);
      return WarmStart{kept.start_time, kept.inputs};
    }
    if (!waiting_.empty() && std::abs(waiting_.back().release_time - plan.release_time) < 1e-9) {
      superseded(waiting_.back());
      waiting_.pop_back();
    }
    waiting_.push_back(std::move(plan));
    return std::nullopt;
  }

  /// Calls on_plan for the records finish() queued, in order.
  void deliver_plan_records() {
    if (plan_records_.empty()) return;
    std::vector<PlanRecord> records = std::exchange(plan_records_, {});
    if (on_plan) {
      for (const PlanRecord& r : records) on_plan(r);
    }
  }

  /// RunSummary::scheduling's text.
  [[nodiscard]] std::string describe_scheduling(const RealtimeThread* realtime,
                                                bool lower_planner) const {
    std::string d;
    if (realtime && realtime->active()) {
      d = "controller SCHED_FIFO " + std::to_string(config_.realtime_priority);
    } else if (lower_planner) {
      d = "planner threads at nice +" + std::to_string(config_.planner_nice);
    } else {
      d = "unchanged";
    }
    if (realtime && !realtime->active()) {
      d += " (SCHED_FIFO: ";
      d += realtime->why();
      d += ")";
    }
    if (!(realtime && realtime->active()) && autogroup_enabled()) {
      // Other sessions' jobs then take their share whatever their nice value (see
      // autogroup_enabled); the controller has no priority over them.
      d += "; autogroup on: jobs of other sessions share the CPU whatever their nice value";
    }
    return d;
  }

  void superseded(const Plan<M>& old) {
    ++summary_.superseded;
    plan_records_.push_back(PlanRecord{old.sequence, old.start_time, old.ready_time,
                                       old.release_time, old.optimization_seconds, old.cost,
                                       PlanOutcome::superseded});
  }

  /// Release time t: the plan waiting for t (if any) replaces the executing one.
  void release_at(double t) {
    while (!waiting_.empty() && waiting_.front().release_time < t - 1e-9) {
      waiting_.pop_front();  // cannot happen with sequential plans; kept for safety
    }
    if (waiting_.empty() || std::abs(waiting_.front().release_time - t) > 1e-9) return;
    Plan<M> next = std::move(waiting_.front());
    waiting_.pop_front();
    const ReferenceState before = executing_.trajectory.sample(t);
    const ReferenceState after = next.trajectory.sample(t);
    ReleaseRecord r{t, next.sequence, (after.position - before.position).norm(),
                    so3::log(before.attitude.transpose() * after.attitude).norm()};
    summary_.max_position_jump = std::max(summary_.max_position_jump, r.position_jump);
    summary_.max_attitude_jump = std::max(summary_.max_attitude_jump, r.attitude_jump);
    summary_.release_times.push_back(t);
    ++summary_.released;
    if (on_plan) {
      on_plan(PlanRecord{next.sequence, next.start_time, next.ready_time, next.release_time,
                         next.optimization_seconds, next.cost, PlanOutcome::released});
    }
    executing_ = std::move(next);
    if (on_release) on_release(r);
  }

  void apply_disturbance(double t) {
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    for (const auto& d : config_.disturbances) {
      if (t >= d.start && t < d.end) f += d.force;
    }
    disturbed_ = !f.isZero();
    disturbance_ = f;
    plant_.set_disturbance(f);
  }

  [[nodiscard]] double predicted_latency() {
    std::lock_guard lock(latency_mutex_);
    if (config_.latency == Latency::fixed || recent_latencies_.empty()) {
      return config_.latency_margin * config_.fixed_latency;
    }
    return config_.latency_margin *
           *std::max_element(recent_latencies_.begin(), recent_latencies_.end());
  }
  void remember_latency(double seconds) {
    std::lock_guard lock(latency_mutex_);
    recent_latencies_.push_back(seconds);
    if (recent_latencies_.size() > 5) recent_latencies_.pop_front();
  }

  /// The planner's horizon steps x dt [s].
  [[nodiscard]] double horizon() const {
    return planner_.dt() * static_cast<double>(planner_.solver().config().steps);
  }

  /// The first release time >= at that is also > now.
  [[nodiscard]] double next_release_at_or_after(double at, double now) const {
    const double period = 1.0 / config_.rates.release;
    double k = std::ceil(at / period - 1e-9);
    if (k * period <= now + 1e-9) k = std::floor(now / period + 1e-9) + 1.0;
    return k * period;
  }

  Planner<M, C>& planner_;
  P& plant_;
  ImpedanceController controller_;
  ModeMachine<State>& modes_;
  CostForMode cost_for_mode_;
  RuntimeConfig config_;
  std::int64_t grid_ticks_;
  std::mt19937_64 noise_;

  Plan<M> executing_;
  std::deque<Plan<M>> waiting_;
  State estimate_ = plant_.estimate();
  State latest_estimate_ = plant_.estimate();
  Vector6d wrench_ = Vector6d::Zero();
  double weight_correction_ = 0.0;  // the weight estimate's force, z_W [N]
  // RuntimeConfig::weight_observer_bandwidth's state; the vertical force (z_W) the controller
  // applied over the last period, gravity compensation and correction included [N].
  bool observer_started_ = false;
  double observer_start_momentum_ = 0.0;
  double observer_integral_ = 0.0;
  double observer_residual_ = 0.0;
  double applied_vertical_force_ = 0.0;
  bool filter_started_ = false;     // RuntimeConfig::estimate_filter_time_constant's state
  Eigen::Vector3d filtered_position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d filtered_velocity_ = Eigen::Vector3d::Zero();  // F_W
  Eigen::Matrix3d filtered_attitude_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d filtered_angular_velocity_ = Eigen::Vector3d::Zero();  // F_B
  bool disturbed_ = false;
  Eigen::Vector3d disturbance_ = Eigen::Vector3d::Zero();  // of the last plant tick, F_W
  double last_time_ = 0.0;
  RunSummary summary_;
  std::vector<PlanRecord> plan_records_;  // for on_plan, queued by finish()
  SharedMutex mutex_;  // real time: executing_, waiting_, estimates, summary_ between threads
  std::mutex latency_mutex_;
  std::deque<double> recent_latencies_;
};

}  // namespace amppi::runtime
