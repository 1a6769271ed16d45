// Solver<Model, Cost>: the sampling-based optimizer of the paper's section III (MPPI, eq. (7)),
// with iterations, caching, warm start, the hold window of section IV-D and smoothing.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <numeric>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "amppi/core/cache_aligned.hpp"
#include "amppi/core/concepts.hpp"
#include "amppi/core/config.hpp"
#include "amppi/core/rng.hpp"
#include "amppi/core/savgol.hpp"
#include "amppi/core/target_clones.hpp"
#include "amppi/core/thread_pool.hpp"

namespace amppi {

/// What one iteration of an update did.
struct IterationStats {
  double min_cost = 0.0;    ///< Lowest finite rollout cost J_min (NaN when none is finite).
  double mean_cost = 0.0;   ///< Mean of the finite rollout costs (NaN when none is finite).
  double max_cost = 0.0;    ///< Highest finite rollout cost (NaN when none is finite).
  double effective_sample_size = 0.0;  ///< (sum w)^2 / sum w^2 of the weights used.
  double lambda = 0.0;      ///< Temperature actually used: w = exp(-(J - J_min) / lambda).
  int finite_rollouts = 0;  ///< Rollouts whose cost was finite (the others got weight 0).
  int simulated_rollouts = 0;  ///< Rollouts simulated (cached ones of the same update are not).
  bool mean_updated = false;   ///< False when no rollout was finite: the mean was kept.
  double seconds = 0.0;        ///< Wall-clock time of the iteration.
};

namespace detail {

/// Whether a state is free of NaN and infinity, where the type lets us tell: an Eigen type
/// (allFinite()), a type with `bool all_finite() const`, one with an ADL `is_finite(x)`, or a
/// floating-point number. Other types are taken as finite.
template <class S>
bool state_is_finite(const S& x) {
  if constexpr (requires { { x.allFinite() } -> std::convertible_to<bool>; }) {
    return x.allFinite();
  } else if constexpr (requires { { x.all_finite() } -> std::convertible_to<bool>; }) {
    return x.all_finite();
  } else if constexpr (requires { { is_finite(x) } -> std::convertible_to<bool>; }) {
    return is_finite(x);
  } else if constexpr (std::is_floating_point_v<S>) {
    return std::isfinite(x);
  } else {
    return true;
  }
}

}  // namespace detail

/// Model Predictive Path Integral optimizer over a Model and a Cost (see core/concepts.hpp).
///
/// Per update from (x0, t0): the mean input sequence (N steps of dt) is shifted by the time
/// since the previous update; then, for each iteration, K input sequences
/// u_k = clamp(mean + eps_k), eps_k ~ N(0, diag(noise_std^2)), are rolled out from x0 in one
/// model copy per worker, their costs J_k = sum_i stage(x_{i+1}, u_i, t0 + i dt) + terminal(x_N)
/// become weights w_k, and the mean moves by rho sum_k w_k (u_k - mean) (eq. (7)).
///
/// Determinism: the noise of rollout k is drawn from the stream keyed by
/// (seed, update number, iteration, k), and all reductions run in a fixed order, so the result
/// is bit-identical for any number of threads.
///
/// Warm start: the mean keeps its absolute timing. An update at t0 re-samples it with a
/// zero-order hold: new step i takes the old input whose step contains t0 + i dt (plus a
/// 1e-9 step tolerance), so a shift by a whole number of steps is an exact shift, and a
/// fractional one keeps every input at the time it was planned for, rounded down to the new grid.
/// Steps past the old end take `default_input`.
///
/// Hold window: with update(x0, t0, hold_until), the steps that start before hold_until
/// (ceil((hold_until - t0) / dt) of them) get no noise and keep their value: what the rollouts
/// simulate there is what the controller is already executing (section IV-D, Fig. 3).
///
/// Slots of an iteration: [0] the noise-free mean (if enabled), then the cached best sequences
/// of the previous iteration (costs reused within an update: the model is deterministic, so
/// their rollouts would give the same cost again; re-simulated after a shift), then sampled ones.
///
/// No heap allocation happens in the rollout loop after construction (the model's and cost's
/// own code aside). The cost used by the rollouts is copied from `cost()` at each update, so a
/// caller changes references and weights between updates through set_cost().
template <class M, class C>
class Solver {
  static_assert(detail::check_model<M>(), "amppi::Solver: the first argument is not a Model");
  static_assert(detail::check_cost<C, M>(), "amppi::Solver: the second argument is not a Cost");

 public:
  using ModelType = M;              ///< The model rolled out.
  using CostType = C;               ///< The cost of a rollout.
  using State = typename M::State;  ///< The model's state.
  using Input = typename M::Input;  ///< The model's input (fixed-size Eigen vector).
  static constexpr int input_size = Input::RowsAtCompileTime;  ///< Dimension of Input.

  /// Throws std::invalid_argument for an invalid configuration (see SolverConfig::validate).
  Solver(const M& model, const C& cost, const SolverConfig& config)
      : config_(checked(config)),
        cost_(cost),
        steps_(static_cast<std::size_t>(config.steps)),
        rollouts_(static_cast<std::size_t>(config.rollouts)),
        pool_(config.threads),
        x0_(model.state()) {
    noise_std_ = config_.noise_std;
    for (Eigen::Index j = 0; j < noise_std_.size(); ++j) {
      const double sigma = noise_std_[j];
      inverse_variance_[j] = sigma > 0.0 ? 1.0 / (sigma * sigma) : 0.0;
    }
    lower_ = config_.input_min.size() ? Input(config_.input_min)
                                      : Input::Constant(-std::numeric_limits<double>::infinity());
    upper_ = config_.input_max.size() ? Input(config_.input_max)
                                      : Input::Constant(std::numeric_limits<double>::infinity());
    default_input_ = config_.default_input.size() ? Input(config_.default_input) : Input::Zero();
    default_input_ = default_input_.cwiseMax(lower_).cwiseMin(upper_);

    noise_free_slots_ = config_.noise_free_sample ? 1 : 0;
    const auto cache_target =
        static_cast<std::size_t>(std::floor(config_.caching_fraction * config_.rollouts));
    cache_size_ = std::min(cache_target, rollouts_ - std::min(rollouts_, noise_free_slots_ + 1));
    if (config_.smoothing_window > 1) {
      smoother_ = SavitzkyGolay(config_.smoothing_window, config_.smoothing_order);
    }

    mean_.assign(steps_, default_input_);
    smoothed_.assign(steps_, default_input_);
    costs_.assign(rollouts_, 0.0);
    if (config_.control_cost_lambda > 0.0) {
      control_terms_.assign(rollouts_, 0.0);
      weighted_mean_.assign(steps_, Input::Zero());
    }
    weights_.assign(rollouts_, 0.0);
    order_.resize(rollouts_);
    cache_inputs_.assign(cache_size_ * steps_, default_input_);
    cache_costs_.assign(cache_size_, 0.0);
    // Summation blocks depend on K and the model only (never on the thread count or
    // use_batch_model): at most ~64 of them, each a whole number of batches for a BatchModel
    // (a chunk's last batch is padded with repeats: 1-rollout blocks at K = 100 ran every
    // 8-lane batch with one real rollout, slower than the scalar model).
    block_size_ = std::max<std::size_t>(1, rollouts_ / 64);
    constexpr auto lanes = static_cast<std::size_t>(batch_lanes);
    block_size_ = (block_size_ + lanes - 1) / lanes * lanes;
    block_owner_.assign(block_count(), 0);
    partial_.assign(block_count() * steps_, default_input_);
    block_sums_.assign(block_count(), BlockSums{});
    block_weights_.assign(block_count(), {0.0, 0.0});
    rollout_states_.reserve(steps_ + 1);
    stats_.reserve(static_cast<std::size_t>(config_.iterations));

    workers_.reserve(static_cast<std::size_t>(config_.threads));
    for (int w = 0; w < config_.threads; ++w) workers_.emplace_back(model, cost, *this);
    pool_.reserve_backup_chunks(block_count());
  }

  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;
  /// Waits for the rollouts still running on other threads (runs that a backup beat).
  ~Solver() { pool_.wait_idle(); }

  /// One update from state x0 at time t0, with no hold window.
  void update(const State& x0, double t0) {
    update(x0, t0, -std::numeric_limits<double>::infinity());
  }

  /// One update from state x0 at time t0; steps starting before hold_until are held.
  /// Throws std::invalid_argument for a non-finite x0 or t0, a NaN hold_until, or a t0 earlier
  /// than the previous update's.
  void update(const State& x0, double t0, double hold_until) {
    if (!detail::state_is_finite(x0)) {
      throw std::invalid_argument("amppi::Solver::update: x0 is not finite");
    }
    if (!std::isfinite(t0)) {
      throw std::invalid_argument("amppi::Solver::update: t0 = " + to_string(t0) +
                                  " (it should be finite)");
    }
    if (std::isnan(hold_until)) {
      throw std::invalid_argument("amppi::Solver::update: hold_until is NaN");
    }
    if (has_mean_ && t0 < time_ - 1e-12) {
      throw std::invalid_argument("amppi::Solver::update: t0 = " + to_string(t0) +
                                  " is earlier than the previous update at " + to_string(time_) +
                                  " (call reset() to start over)");
    }
    const auto update_start = Clock::now();
    shift_to(t0);
    const double dt = config_.dt;
    const double held = std::ceil((hold_until - t0) / dt - 1e-9);
    hold_steps_ = held <= 0.0 ? 0 : static_cast<std::size_t>(std::min<double>(held, steps_));
    x0_ = x0;
    ++update_serial_;  // the workers' copies and held steps are those of an earlier update
    stats_.clear();

    for (int iteration = 0; iteration < config_.iterations; ++iteration) {
      const auto start = Clock::now();
      IterationStats s;
      s.simulated_rollouts = sample_and_roll_out(static_cast<std::uint64_t>(iteration));
      compute_weights(s);
      if (s.finite_rollouts > 0) {
        update_mean();
        refill_cache();
        s.mean_updated = true;
      }
      s.seconds = seconds_since(start);
      stats_.push_back(s);
    }
    roll_out_mean();
    ++updates_;
    update_seconds_ = seconds_since(update_start);
  }

  /// The optimal input sequence after the last update: steps() inputs, the first applying over
  /// [time(), time() + dt).
  [[nodiscard]] const std::vector<Input>& inputs() const noexcept { return mean_; }
  /// States of the rollout of inputs() from the last x0: steps() + 1 states, x0 first.
  [[nodiscard]] const std::vector<State>& rollout() const noexcept { return rollout_states_; }
  /// Cost of rollout() (NaN or infinite when the model or cost broke down along it).
  [[nodiscard]] double rollout_cost() const noexcept { return rollout_cost_; }
  /// Per-iteration statistics of the last update.
  [[nodiscard]] const std::vector<IterationStats>& stats() const noexcept { return stats_; }
  /// Wall-clock seconds of the last update, the optimal rollout included.
  [[nodiscard]] double update_seconds() const noexcept { return update_seconds_; }
  /// Time of inputs()[0]: t0 of the last update.
  [[nodiscard]] double time() const noexcept { return time_; }
  /// Number of held steps in the last update.
  [[nodiscard]] std::size_t hold_steps() const noexcept { return hold_steps_; }
  /// Number of updates so far.
  [[nodiscard]] std::uint64_t updates() const noexcept { return updates_; }
  /// Number of cached rollouts per iteration (floor(caching_fraction K), leaving room for the
  /// noise-free and at least one sampled rollout).
  [[nodiscard]] std::size_t cache_size() const noexcept { return cache_size_; }
  /// The configuration, as validated at construction.
  [[nodiscard]] const SolverConfig& config() const noexcept { return config_; }

  /// The cost that the next update copies into its rollouts.
  [[nodiscard]] const C& cost() const noexcept { return cost_; }
  /// Replaces cost(); takes effect at the next update.
  void set_cost(const C& cost) { cost_ = cost; }

  /// Costs of the last iteration's rollouts, as the weighting saw them (with
  /// SolverConfig::control_cost_lambda, the control-cost term included).
  [[nodiscard]] std::span<const double> costs() const noexcept { return costs_; }
  /// Normalised weights of the last iteration's rollouts, indexed as costs().
  [[nodiscard]] std::span<const double> weights() const noexcept { return weights_; }
  /// Input sequence of rollout k of the last iteration.
  [[nodiscard]] std::span<const Input> sample_inputs(std::size_t k) const {
    check_rollout_index(k);
    return {sample_row(k), steps_};
  }
  /// States of rollout k of the last iteration (steps() + 1, x0 first); needs record_rollouts.
  [[nodiscard]] std::span<const State> sample_states(std::size_t k) const {
    check_rollout_index(k);
    if (!config_.record_rollouts) {
      throw std::logic_error("amppi::Solver::sample_states: record_rollouts is off");
    }
    const Worker& owner = workers_[static_cast<std::size_t>(block_owner_[k / block_size_])];
    return {owner.states.data() + k * (steps_ + 1), steps_ + 1};
  }

  /// Replaces the warm start: the mean becomes `inputs` (clamped; padded with default_input
  /// or cut to steps()), its first step applying at `time`, and the cache is dropped. A runtime
  /// uses it to rewind the planner to the trajectory the controller really executes, after a
  /// plan that came too late was discarded. Throws std::invalid_argument for a non-finite time
  /// or an input that is NaN or not finite after clamping, and then changes nothing.
  void warm_start(double time, std::span<const Input> inputs) {
    if (!std::isfinite(time)) {
      throw std::invalid_argument("amppi::Solver::warm_start: time = " + to_string(time) +
                                  " (it should be finite)");
    }
    const std::size_t given = std::min(inputs.size(), steps_);
    for (std::size_t i = 0; i < given; ++i) {  // all checks first: the strong guarantee
      if (inputs[i].hasNaN() || !clamp(inputs[i]).allFinite()) {
        throw std::invalid_argument("amppi::Solver::warm_start: inputs[" + std::to_string(i) +
                                    "] is not finite");
      }
    }
    for (std::size_t i = 0; i < steps_; ++i) {
      mean_[i] = i < given ? clamp(inputs[i]) : default_input_;
    }
    time_ = time;
    has_mean_ = true;
    cache_valid_ = false;
    cache_costs_known_ = false;
  }

  /// Calls fn(thread) once on each of the solver's threads (SolverConfig::threads of them; the
  /// calling thread is thread 0), concurrently, and returns when all have: for what must run on
  /// the thread itself, such as lowering its scheduling priority. Not during an update.
  template <class F>
  void for_each_thread(F&& fn) {
    pool_.wait_idle();
    pool_.for_each_worker(std::forward<F>(fn));
  }

  /// Calls fn(model) on each thread's copy of the model, one after another on the calling
  /// thread, to change what the rollouts simulate (a parameter learnt online, say); fn must
  /// leave the copies alike, or the result would depend on which thread ran which rollout.
  /// The costs remembered for the cached rollouts are forgotten, and a lane-parallel model
  /// (BatchModel) is rebuilt from the edited one. Not during an update.
  template <class F>
  void edit_models(F&& fn) {
    pool_.wait_idle();  // no rollout a backup beat may still use a model
    for (Worker& w : workers_) {
      fn(w.model);
      w.batch = BatchSlot(w.model, static_cast<std::size_t>(batch_lanes));
    }
    cache_costs_known_ = false;
  }

  /// Forgets the warm start: the next update starts from default_input everywhere.
  void reset() {
    has_mean_ = false;
    cache_valid_ = false;
    std::fill(mean_.begin(), mean_.end(), default_input_);
  }

 private:
  using Clock = std::chrono::steady_clock;

  static constexpr bool has_batch = BatchModel<M>;
  static constexpr int batch_lanes = [] {
    if constexpr (BatchModel<M>) {
      return static_cast<int>(M::Batch::lanes);
    } else {
      return 1;
    }
  }();

  // A worker's lane-parallel model (BatchModel), a state to read lanes into, and the rollouts
  // of the current chunk waiting for a full batch; empty for a model without M::Batch.
  struct NoBatch {
    NoBatch(const M& /*model*/, std::size_t /*pending*/) {}
  };
  struct WithBatch {
    WithBatch(const M& model, std::size_t pending_capacity)
        : batch(model), lane_state(model.state()) {
      pending.reserve(pending_capacity);
    }
    typename M::Batch batch;
    State lane_state;
    std::vector<std::size_t> pending;
  };
  using BatchSlot = std::conditional_t<has_batch, WithBatch, NoBatch>;

  static constexpr bool has_snapshot = SnapshotModel<M>;
  // A worker's run of the held steps of the current update (SnapshotModel): the model saved at
  // their end, their stage costs summed from the first, and the states after each of them.
  struct NoHeldSteps {
    explicit NoHeldSteps(std::size_t /*steps*/) {}
  };
  struct HeldSteps {
    explicit HeldSteps(std::size_t steps) { states.reserve(steps); }
    std::uint64_t update = 0;  // update_serial_ of the update they were run for (0: none)
    bool saved = false;        // the model could save itself after them
    double cost = 0.0;
    std::vector<State> states;
    typename M::Snapshot snapshot{};
  };
  using HeldStepsSlot = std::conditional_t<has_snapshot, HeldSteps, NoHeldSteps>;

  // Per block: finite costs' min, max, sum and count (the weights' sums: block_weights_).
  struct BlockSums {
    double lo = 0.0, hi = 0.0, cost = 0.0;
    int finite = 0;
  };

  // What a worker owns: its model and cost, its copy of what the rollouts of the current
  // update and iteration read (made in prepare_block, so that a rollout never reads the
  // solver's own data, which the caller changes between iterations: a rollout that a backup
  // beat may still be running then), and what its rollouts write (published by commit_block;
  // the input sequences and states stay here, read from the block's owner).
  // Cache-line aligned: a model's state is written at every step, and two workers' models
  // sharing a line would make the threads fight over it (false sharing).
  struct alignas(64) Worker {
    Worker(const M& m, const C& c, const Solver& solver)
        : model(m),
          cost(c),
          noise(solver.steps_ * static_cast<std::size_t>(input_size)),
          batch(m, static_cast<std::size_t>(batch_lanes)),
          held(solver.steps_),
          x0(m.state()),
          mean(solver.steps_, solver.default_input_),
          weighted_mean(solver.config_.control_cost_lambda > 0.0 ? solver.steps_ : 0),
          samples(solver.rollouts_ * solver.steps_, solver.default_input_),
          block_sum(solver.steps_, Input::Zero()),
          costs(solver.rollouts_, 0.0),
          control_terms(solver.config_.control_cost_lambda > 0.0 ? solver.rollouts_ : 0, 0.0) {
      if (solver.config_.record_rollouts) {
        states.assign(solver.rollouts_ * (solver.steps_ + 1), m.state());
      }
    }
    M model;
    C cost;                                                  // the update's cost_
    std::vector<float, CacheAlignedAllocator<float>> noise;  // its own cache lines
    BatchSlot batch;
    HeldStepsSlot held;
    // Copies of the update's x0, time, hold window and number, and of the iteration's mean.
    std::uint64_t update = 0;  // update_serial_ they were copied for (0: none)
    std::uint64_t phase = 0;   // phase_serial_ the iteration's part was copied for
    State x0;
    double time = 0.0;
    std::size_t hold_steps = 0;
    std::uint64_t updates = 0;
    std::uint64_t iteration = 0;
    std::size_t cache_begin = 0, cache_end = 0;
    bool reuse_cached_costs = false;
    std::vector<Input> mean;
    std::vector<Input> weighted_mean;
    // Its rollouts' results, indexed as the solver's: K x N inputs, K costs and control terms,
    // K x (N + 1) states (record_rollouts), the sums of the block it ran last.
    std::vector<Input> samples;
    // update_mean's weighted sum of one block, made here and then copied to the solver's
    // partial_ in one go (see update_mean).
    std::vector<Input> block_sum;
    std::vector<double> costs;
    std::vector<double> control_terms;
    std::vector<State> states;
    BlockSums sums;
  };

  // The rollouts of one iteration, as the pool's BackupTask.
  struct RolloutTask {
    Solver* solver;
    void prepare(int w, std::size_t b) const { solver->prepare_block(w, b); }
    void run(int w, std::size_t b, const ChunkRun& run) const { solver->roll_out_block(w, b, run); }
    void commit(int w, std::size_t b) const { solver->commit_block(w, b); }
  };

  static const SolverConfig& checked(const SolverConfig& config) {
    config.validate(input_size);
    return config;
  }
  static std::string to_string(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  static double seconds_since(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
  }
  void check_rollout_index(std::size_t k) const {
    if (k >= rollouts_) {
      throw std::out_of_range("amppi::Solver: rollout " + std::to_string(k) + " of " +
                              std::to_string(rollouts_));
    }
  }

  [[nodiscard]] Input clamp(const Input& u) const { return u.cwiseMax(lower_).cwiseMin(upper_); }

  /// Zero-order-hold re-sampling of a sequence onto the grid starting `shift` steps later.
  void shift_sequence(Input* sequence, double shift) const {
    for (std::size_t i = 0; i < steps_; ++i) {
      const double source = std::floor(shift + static_cast<double>(i) + 1e-9);
      sequence[i] = source < static_cast<double>(steps_)
                        ? sequence[static_cast<std::size_t>(source)]
                        : default_input_;
    }
  }

  void shift_to(double t0) {
    if (!has_mean_) {
      std::fill(mean_.begin(), mean_.end(), default_input_);
      has_mean_ = true;
      cache_valid_ = false;
      time_ = t0;
      return;
    }
    const double shift = std::max(0.0, (t0 - time_) / config_.dt);
    // Sources are never before their targets (shift >= 0), so the in-place pass is safe.
    shift_sequence(mean_.data(), shift);
    for (std::size_t c = 0; c < cache_size_ && cache_valid_; ++c) {
      shift_sequence(cache_inputs_.data() + c * steps_, shift);
    }
    cache_costs_known_ = false;  // new x0: cached sequences must be rolled out again
    time_ = t0;
  }

  /// Fills the input sequences of all slots and rolls out those whose cost is not known.
  int sample_and_roll_out(std::uint64_t iteration) {
    phase_iteration_ = iteration;
    phase_cache_begin_ = noise_free_slots_;
    phase_cache_end_ = phase_cache_begin_ + (cache_valid_ ? cache_size_ : 0);
    phase_reuse_cached_costs_ = cache_costs_known_ && !config_.record_rollouts;
    ++phase_serial_;
    if (config_.control_cost_lambda > 0.0) {
      for (std::size_t i = 0; i < steps_; ++i) {
        weighted_mean_[i] = mean_[i].cwiseProduct(inverse_variance_);  // once, for every rollout
      }
    }
    // One summation block per chunk: ~64 chunks balance the workers to within ~1/64 of the
    // phase, and update_mean finds each block's samples in the cache of the worker that drew
    // it. A block that a descheduled worker holds is rolled out again by a free one (a backup:
    // ThreadPool::parallel_for_with_backups), so no iteration waits for one worker.
    pool_.parallel_for_with_backups(block_count(), RolloutTask{this});
    std::size_t simulated = rollouts_;
    if (phase_reuse_cached_costs_) simulated -= phase_cache_end_ - phase_cache_begin_;
    return static_cast<int>(simulated);
  }

  /// The worker's copies of this update's and this iteration's inputs (see Worker), if it has
  /// not made them yet.
  void copy_inputs(Worker& worker) const {
    if (worker.update != update_serial_) {
      worker.cost = cost_;
      worker.x0 = x0_;
      worker.time = time_;
      worker.hold_steps = hold_steps_;
      worker.updates = updates_;
      worker.update = update_serial_;
    }
    if (worker.phase != phase_serial_) {
      std::copy(mean_.begin(), mean_.end(), worker.mean.begin());
      if (config_.control_cost_lambda > 0.0) {
        std::copy(weighted_mean_.begin(), weighted_mean_.end(), worker.weighted_mean.begin());
      }
      worker.iteration = phase_iteration_;
      worker.cache_begin = phase_cache_begin_;
      worker.cache_end = phase_cache_end_;
      worker.reuse_cached_costs = phase_reuse_cached_costs_;
      worker.phase = phase_serial_;
    }
  }

  /// RolloutTask::prepare: the worker's copies of the inputs, and of the cached sequences (and
  /// their costs, where known) of block b.
  void prepare_block(int w, std::size_t b) {
    Worker& worker = workers_[static_cast<std::size_t>(w)];
    copy_inputs(worker);
    const std::size_t begin = std::max(b * block_size_, worker.cache_begin);
    const std::size_t end = std::min(block_end(b), worker.cache_end);
    for (std::size_t k = begin; k < end; ++k) {
      const Input* cached = cache_inputs_.data() + (k - worker.cache_begin) * steps_;
      Input* u = worker.samples.data() + k * steps_;
      std::copy(cached, cached + steps_, u);
      // The held part is the mean's, whatever the cached sequence had there.
      std::copy(worker.mean.begin(),
                worker.mean.begin() + static_cast<std::ptrdiff_t>(worker.hold_steps), u);
      if (worker.reuse_cached_costs) worker.costs[k] = cache_costs_[k - worker.cache_begin];
    }
  }

  /// RolloutTask::run: samples and rolls out block b in the worker's own storage; stops early
  /// once another worker has committed the block.
  void roll_out_block(int w, std::size_t b, const ChunkRun& run) {
    Worker& worker = workers_[static_cast<std::size_t>(w)];
    const std::size_t begin = b * block_size_;
    const std::size_t end = block_end(b);
    const bool control = config_.control_cost_lambda > 0.0;
    if constexpr (has_batch) worker.batch.pending.clear();  // none left by an exception
    for (std::size_t k = begin; k < end; ++k) {
      if (run.superseded()) return;
      Input* u = worker.samples.data() + k * steps_;
      if (k < worker.cache_begin) {
        std::copy(worker.mean.begin(), worker.mean.end(), u);  // within the bounds
      } else if (k < worker.cache_end) {
        if (worker.reuse_cached_costs) {  // the sequence and cost are prepare_block's
          if (control) worker.costs[k] += control_cost(worker, u, k);
          continue;
        }
      } else {
        sample(worker, StreamKey{config_.seed, worker.updates, worker.iteration, k}, u);
      }
      if constexpr (has_batch) {
        if (config_.use_batch_model) {
          worker.batch.pending.push_back(k);
          if (static_cast<int>(worker.batch.pending.size()) == batch_lanes) {
            simulate_batch(worker);
          }
          continue;
        }
      }
      worker.costs[k] = simulate(worker, u, state_record(worker, k), &run);
    }
    if constexpr (has_batch) {
      if (!worker.batch.pending.empty()) simulate_batch(worker);
    }
    if (control) {
      for (std::size_t k = std::max(begin, worker.cache_begin); k < end; ++k) {
        if (worker.reuse_cached_costs && k < worker.cache_end) continue;  // added above
        worker.costs[k] += control_cost(worker, worker.samples.data() + k * steps_, k);
      }
    }
    summarize_costs(worker, b);  // while the costs are in this core's cache
  }

  /// RolloutTask::commit: block b's costs and sums into the solver's; its samples and states
  /// are read from this worker from now on.
  void commit_block(int w, std::size_t b) {
    const Worker& worker = workers_[static_cast<std::size_t>(w)];
    block_owner_[b] = w;
    block_sums_[b] = worker.sums;
    const auto begin = static_cast<std::ptrdiff_t>(b * block_size_);
    const auto end = static_cast<std::ptrdiff_t>(block_end(b));
    std::copy(worker.costs.begin() + begin, worker.costs.begin() + end, costs_.begin() + begin);
    if (config_.control_cost_lambda > 0.0) {
      std::copy(worker.control_terms.begin() + begin, worker.control_terms.begin() + end,
                control_terms_.begin() + begin);
    }
  }

  /// Input sequence of rollout k of the last iteration: in the worker that committed its block.
  [[nodiscard]] const Input* sample_row(std::size_t k) const {
    const Worker& owner = workers_[static_cast<std::size_t>(block_owner_[k / block_size_])];
    return owner.samples.data() + k * steps_;
  }

  /// SolverConfig::control_cost_lambda's term for the inputs u of rollout k, around the mean
  /// they were drawn from; remembered per rollout, so that the cache keeps the rollout's own
  /// cost (refill_cache) and the term follows the mean of the iteration that reuses it.
  double control_cost(Worker& worker, const Input* u, std::size_t k) const {
    double sum = 0.0;
    for (std::size_t i = worker.hold_steps; i < steps_; ++i) {
      sum += worker.weighted_mean[i].dot(u[i] - worker.mean[i]);
    }
    const double term = config_.control_cost_lambda * sum;
    worker.control_terms[k] = term;
    return term;
  }

  State* state_record(Worker& worker, std::size_t k) const {
    return config_.record_rollouts ? worker.states.data() + k * (steps_ + 1) : nullptr;
  }

  void sample(Worker& worker, const StreamKey& key, Input* u) const {
    NormalStream(key).fill(worker.noise.data(), worker.noise.size());
    for (std::size_t i = 0; i < worker.hold_steps; ++i) u[i] = worker.mean[i];
    const float* eps = worker.noise.data();
    for (std::size_t i = worker.hold_steps; i < steps_; ++i) {
      const Eigen::Map<const Eigen::Matrix<float, input_size, 1>> noise(
          eps + i * static_cast<std::size_t>(input_size));
      u[i] = clamp(worker.mean[i] + noise_std_.cwiseProduct(noise.template cast<double>()));
    }
  }

  /// Rolls out u from x0 in the worker's model; returns J (eq. (6)). Records states if asked.
  /// A SnapshotModel starts after the held steps, which every rollout of an update shares (u
  /// holds the mean's inputs there): from the worker's save, with their cost and states. The
  /// same steps in the same order either way, so the same bits. Reads the worker's copies of
  /// the update's inputs (copy_inputs). Returns NaN early once `run` is superseded.
  double simulate(Worker& worker, const Input* u, State* record, const ChunkRun* run) const {
    std::size_t first = 0;
    double cost = 0.0;
    if constexpr (has_snapshot) {
      if (worker.hold_steps > 0 && run_held_steps(worker)) {
        const HeldSteps& held = worker.held;
        worker.model.restore(held.snapshot);
        first = worker.hold_steps;
        cost = held.cost;
        if (record) std::copy(held.states.begin(), held.states.end(), record + 1);
      }
    }
    if (first == 0) worker.model.reset(worker.x0);
    if (record) record[0] = worker.x0;
    for (std::size_t i = first; i < steps_; ++i) {
      if (run != nullptr && run->superseded()) return std::numeric_limits<double>::quiet_NaN();
      advance(worker, u[i], i, cost);
      if (record) record[i + 1] = worker.model.state();
    }
    cost += worker.cost.terminal(worker.model.state());
    return cost;
  }

  /// Step i of a rollout in the worker's model under u_i, its stage cost added to `cost`; the
  /// one step of simulate() and run_held_steps(), which must give the same bits.
  void advance(Worker& worker, const Input& u_i, std::size_t i, double& cost) const {
    worker.model.step(u_i, config_.dt);
    const State& x = worker.model.state();
    cost += worker.cost.stage(x, u_i, worker.time + static_cast<double>(i) * config_.dt);
  }

  /// The held steps of this update from x0 under the mean's inputs, run once per worker and
  /// update as simulate() would run them, then the model saved; whether it could save.
  bool run_held_steps(Worker& worker) const
    requires has_snapshot
  {
    HeldSteps& held = worker.held;
    if (held.update == worker.update) return held.saved;
    worker.model.reset(worker.x0);
    double cost = 0.0;
    held.states.clear();
    for (std::size_t i = 0; i < worker.hold_steps; ++i) {
      advance(worker, worker.mean[i], i, cost);
      held.states.push_back(worker.model.state());
    }
    held.cost = cost;
    held.saved = worker.model.save(held.snapshot);
    held.update = worker.update;  // last: a step that threw leaves the run to be redone
    return held.saved;
  }

  /// Calls fn(worker, b) for every summation block, split as the rollouts were: each worker first
  /// takes the blocks of its home range in the rollout call (ThreadPool::home_begin), which it
  /// drew unless another worker took them over, so their samples are still in that core's cache.
  /// Each worker's share is kBlockParts chunks of the pool's, so that a worker that is busy or
  /// descheduled has its chunks not yet begun taken by whoever is free, and no phase waits for
  /// more than a chunk already begun. All run on the caller when K is too small for a fork to
  /// pay. fn writes only block b's results (and worker's own scratch), so the outcome never
  /// depends on the thread count or on who ran a block.
  ///
  /// The chunks are claimed from the pool's per-worker ranges (a cache line each, written by one
  /// worker). An earlier version claimed every block through an atomic flag that the caller
  /// reset before each pass; on this project's 2-core VM, where a cache line takes ~0.25 us to
  /// move between the cores, a pass over the weights at K = 1000 then took 7.5-8.4 us on two
  /// threads against 5.7 us on one, and BM_Pendulum's whole update at K = 1000 on two threads
  /// 302 us against 296.5 us split this way (medians, four interleaved rounds).
  template <class F>
  void for_each_block(F&& fn) {
    const std::size_t blocks = block_count();
    if (rollouts_ < kParallelBlocksMin || pool_.size() == 1) {
      for (std::size_t b = 0; b < blocks; ++b) fn(0, b);
      return;
    }
    const int workers = pool_.size();
    pool_.parallel_for(static_cast<std::size_t>(workers) * kBlockParts, 1,
                       [&](int worker, std::size_t chunk, std::size_t) {
                         const int home = static_cast<int>(chunk / kBlockParts);
                         const std::size_t part = chunk % kBlockParts;
                         const std::size_t first = pool_.home_begin(home, blocks);
                         const std::size_t count = pool_.home_begin(home + 1, blocks) - first;
                         const std::size_t end = first + (part + 1) * count / kBlockParts;
                         for (std::size_t b = first + part * count / kBlockParts; b < end; ++b) {
                           fn(worker, b);
                         }
                       });
  }

  /// Number of summation blocks (block_size_ rollouts each, the last maybe fewer).
  [[nodiscard]] std::size_t block_count() const noexcept {
    return (rollouts_ + block_size_ - 1) / block_size_;
  }

  /// Rolls out the worker's pending rollouts (at most batch_lanes) together in its M::Batch,
  /// writing their costs as simulate() would: per lane, the same sums in the same order. Lanes
  /// left over in a short batch repeat the last rollout and are discarded.
  ///
  /// The rollouts themselves run in roll_out_lanes, compiled for AVX2 beside the baseline.
  void simulate_batch(Worker& worker) {
    if (std::exception_ptr error = roll_out_lanes(worker)) std::rethrow_exception(error);
  }

  /// simulate_batch's work. Compiled for AVX2 beside the baseline (AMPPI_TARGET_CLONES), with the
  /// model's step and the cost inlined into each version (flatten): a model written once
  /// (TemplatedModel) gets AVX2 code in a portable build without asking for it; otherwise its
  /// step is called out of line as baseline code (the pendulum's rollouts at 4 lanes: 165 us
  /// per 1000 so, 100 us with it).
  /// What the model or the cost throws is caught here and returned, to be rethrown outside: with
  /// GCC 12 an exception that leaves a function with target_clones ends in std::terminate
  /// (runtime_test's throwing cost showed it).
  AMPPI_TARGET_CLONES [[gnu::flatten]] std::exception_ptr roll_out_lanes(Worker& worker) noexcept {
    if constexpr (has_batch) {
      try {
        auto& slot = worker.batch;
        constexpr auto lanes = static_cast<std::size_t>(batch_lanes);
        const std::size_t n = slot.pending.size();
        std::array<const Input*, lanes> sequence;
        std::array<State*, lanes> record{};
        for (std::size_t l = 0; l < lanes; ++l) {
          sequence[l] = worker.samples.data() + slot.pending[std::min(l, n - 1)] * steps_;
          if (l < n) record[l] = state_record(worker, slot.pending[l]);
          if (record[l]) record[l][0] = worker.x0;
        }
        std::array<double, lanes> cost{};
        std::array<const Input*, lanes> u;
        const bool recording = config_.record_rollouts;
        slot.batch.reset(worker.x0);
        for (std::size_t i = 0; i < steps_; ++i) {
          for (std::size_t l = 0; l < lanes; ++l) u[l] = sequence[l] + i;
          slot.batch.step(u, config_.dt);
          const double t = worker.time + static_cast<double>(i) * config_.dt;
          if constexpr (BatchCostFor<C, M>) {
            const std::array<double, lanes> stage = worker.cost.stage(slot.batch, u, t);
            // Every lane, a fixed count that vectorises (the padding lanes' sums are dropped).
            for (std::size_t l = 0; l < lanes; ++l) cost[l] += stage[l];
            if (recording) {
              for (std::size_t l = 0; l < n; ++l) {
                slot.batch.read(static_cast<int>(l), record[l][i + 1]);
              }
            }
          } else {
            for (std::size_t l = 0; l < n; ++l) {
              slot.batch.read(static_cast<int>(l), slot.lane_state);
              cost[l] += worker.cost.stage(slot.lane_state, *u[l], t);
              if (record[l]) record[l][i + 1] = slot.lane_state;
            }
          }
        }
        for (std::size_t l = 0; l < n; ++l) {
          slot.batch.read(static_cast<int>(l), slot.lane_state);
          cost[l] += worker.cost.terminal(slot.lane_state);
          worker.costs[slot.pending[l]] = cost[l];
        }
        slot.pending.clear();
      } catch (...) {
        return std::current_exception();
      }
    } else {
      (void)worker;
    }
    return nullptr;
  }

  /// Min, max, sum and count of the finite costs of block b, which the worker rolled out, into
  /// its sums.
  void summarize_costs(Worker& worker, std::size_t b) const {
    BlockSums& sums = worker.sums;
    sums.lo = std::numeric_limits<double>::infinity();
    sums.hi = -std::numeric_limits<double>::infinity();
    sums.cost = 0.0;
    sums.finite = 0;
    for (std::size_t k = b * block_size_; k < block_end(b); ++k) {
      const double j = worker.costs[k];
      if (!std::isfinite(j)) continue;
      sums.lo = std::min(sums.lo, j);
      sums.hi = std::max(sums.hi, j);
      sums.cost += j;
      ++sums.finite;
    }
  }

  /// Turns costs_ into normalised weights_ (see Weighting); non-finite costs get weight 0.
  /// Block-wise (see for_each_block), the blocks' partial results combined in block order.
  void compute_weights(IterationStats& s) {
    const double inf = std::numeric_limits<double>::infinity();
    // block_sums_[b].lo, hi, cost, finite were set as block b's rollouts finished.
    double lo = inf, hi = -inf, sum = 0.0;
    int finite = 0;
    for (const BlockSums& sums : block_sums_) {
      lo = std::min(lo, sums.lo);
      hi = std::max(hi, sums.hi);
      sum += sums.cost;
      finite += sums.finite;
    }
    s.finite_rollouts = finite;
    if (finite == 0) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      s.min_cost = s.mean_cost = s.max_cost = nan;
      s.effective_sample_size = 0.0;
      s.lambda = nan;
      std::fill(weights_.begin(), weights_.end(), 0.0);
      return;
    }
    s.min_cost = lo;
    s.max_cost = hi;
    s.mean_cost = sum / finite;
    // Half the range, from halves: finite even when hi - lo itself overflows (costs of
    // +-1.5e308 are finite, their difference is not).
    const double half_range = 0.5 * hi - 0.5 * lo;
    const double range = 2.0 * half_range;  // may be +inf
    cost_lo_ = lo;
    cost_half_range_ = half_range;
    // Every scheme is w = exp(-beta * (J - J_min) / range), with its own beta = range / lambda.
    double beta = 0.0;
    if (half_range > 0.0) {
      switch (config_.weighting) {
        case Weighting::fixed_lambda:
          beta = range / config_.lambda;
          break;
        case Weighting::range_normalized:
          beta = config_.inverse_temperature;
          break;
        case Weighting::adaptive:
          beta = adaptive_beta(finite);
          break;
      }
    }
    const double ess = assign_weights(beta);
    s.effective_sample_size = ess;
    s.lambda = config_.weighting == Weighting::fixed_lambda && half_range > 0.0 ? config_.lambda
               : beta > 0.0                                                    ? range / beta
                                                                               : inf;
    // update_mean(), which always follows when a cost is finite, divides the weights by
    // weight_total_ in the pass that reads them.
  }

  /// weights_ = exp(-beta (J - J_min) / range), not yet normalised (0 for non-finite costs);
  /// sets weight_total_ and returns the effective sample size (sum w)^2 / sum w^2. The
  /// normalised cost e = (J - J_min) / range in [0, 1] is computed from halves, so that it stays
  /// finite when the costs' range overflows; beta may be +inf (fixed lambda over such a range),
  /// and the best rollout (e = 0) still gets weight 1.
  double assign_weights(double beta) {
    const double lo = cost_lo_, half_range = cost_half_range_;
    for_each_block([&](int, std::size_t b) {
      double total = 0.0, squares = 0.0;
      for (std::size_t k = b * block_size_; k < block_end(b); ++k) {
        const double j = costs_[k];
        const double e = half_range > 0.0 ? (0.5 * j - 0.5 * lo) / half_range : 0.0;
        const double w = std::isfinite(j) ? (e > 0.0 ? std::exp(-beta * e) : 1.0) : 0.0;
        weights_[k] = w;
        total += w;
        squares += w * w;
      }
      block_weights_[b] = {total, squares};
    });
    double total = 0.0, squares = 0.0;
    for (const auto& [weight, weight_squared] : block_weights_) {
      total += weight;
      squares += weight_squared;
    }
    weight_total_ = total;
    return total * total / squares;
  }

  /// Bisection in log(beta) for ESS(beta) = target * finite; ESS falls as beta grows.
  double adaptive_beta(int finite) {
    const double target = config_.target_ess_fraction * finite;
    const double tolerance = config_.ess_tolerance * finite;
    double log_lo = std::log(1e-6), log_hi = std::log(1e6);
    double beta = 1.0;
    for (int i = 0; i < 100; ++i) {
      beta = std::exp(0.5 * (log_lo + log_hi));
      const double ess = assign_weights(beta);
      if (std::abs(ess - target) <= tolerance) break;
      (ess > target ? log_lo : log_hi) = std::log(beta);
    }
    return beta;
  }

  /// mean += rho sum_k w_k (u_k - mean) over the free steps (eq. (7)), then smoothing.
  ///
  /// The sum runs in two passes, each in a fixed order, so the result is the same for any
  /// number of threads: (1) per block of block_size_ rollouts, over its rollouts in order, by the
  /// worker that drew the block where it can (see for_each_block: its K x N samples are still in
  /// that core's cache; reading them from the other core instead cost as much as the rollouts
  /// themselves, and a two-thread update of a cheap model was no faster than one); (2) over the
  /// blocks in order, on the caller.
  void update_mean() {
    const double rho = config_.step_size;
    const std::size_t first = hold_steps_;
    const std::size_t blocks = block_count();
    const double total = weight_total_;
    for_each_block([&](int worker, std::size_t b) {
      // Summed in the worker's own storage, then copied out once: partial_'s lines were read by
      // the caller at the last update, and summing there made the block's first store to each
      // wait for the other core to give it up (see for_each_block; about 1 us of the update at
      // K = 1000 on two threads).
      Input* sum = workers_[static_cast<std::size_t>(worker)].block_sum.data();
      for (std::size_t i = first; i < steps_; ++i) sum[i] = Input::Zero();
      for (std::size_t k = b * block_size_; k < block_end(b); ++k) {
        const double weight = weights_[k] /= total;  // normalised here, where it is read
        if (weight == 0.0) continue;
        const Input* u = sample_row(k);
        for (std::size_t i = first; i < steps_; ++i) sum[i] += weight * u[i];
      }
      std::copy(sum + first, sum + steps_, partial_.data() + b * steps_ + first);
    });
    // At most ~64 blocks: cheaper on the caller than a fork.
    for (std::size_t i = first; i < steps_; ++i) {
      Input total = partial_[i];
      for (std::size_t b = 1; b < blocks; ++b) total += partial_[b * steps_ + i];
      mean_[i] = clamp(mean_[i] + rho * (total - mean_[i]));
    }
    if (smoother_.enabled()) {
      smoother_.smooth(mean_, smoothed_, hold_steps_);
      // Edge fits may overshoot: clamp again so the mean stays within the bounds.
      for (std::size_t i = hold_steps_; i < steps_; ++i) mean_[i] = clamp(smoothed_[i]);
    }
  }

  /// Keeps the best cache_size_ finite rollouts of this iteration (ties: lower index first).
  void refill_cache() {
    if (cache_size_ == 0) return;
    std::iota(order_.begin(), order_.end(), std::size_t{0});
    const auto better = [&](std::size_t a, std::size_t b) {
      const double ca = std::isfinite(costs_[a]) ? costs_[a] : std::numeric_limits<double>::infinity();
      const double cb = std::isfinite(costs_[b]) ? costs_[b] : std::numeric_limits<double>::infinity();
      return ca < cb || (ca == cb && a < b);
    };
    std::partial_sort(order_.begin(), order_.begin() + static_cast<std::ptrdiff_t>(cache_size_),
                      order_.end(), better);
    for (std::size_t c = 0; c < cache_size_; ++c) {
      const std::size_t k = order_[c];
      const Input* u = sample_row(k);
      std::copy(u, u + steps_, cache_inputs_.begin() + static_cast<std::ptrdiff_t>(c * steps_));
      // The rollout's own cost: the control-cost term is added anew around the next mean.
      cache_costs_[c] =
          config_.control_cost_lambda > 0.0 ? costs_[k] - control_terms_[k] : costs_[k];
    }
    cache_valid_ = true;
    cache_costs_known_ = true;
  }

  /// The optimal rollout: inputs() from x0, recorded in rollout_states_, on the caller's own
  /// worker (its copies brought up to date first: it may have rolled out nothing this update).
  void roll_out_mean() {
    ++phase_serial_;
    Worker& worker = workers_.front();
    copy_inputs(worker);
    rollout_states_.assign(steps_ + 1, x0_);
    rollout_cost_ = simulate(worker, mean_.data(), rollout_states_.data(), nullptr);
  }

  SolverConfig config_;
  C cost_;
  std::size_t steps_;
  std::size_t rollouts_;
  ThreadPool pool_;
  std::vector<Worker> workers_;

  Input noise_std_ = Input::Zero();
  Input inverse_variance_ = Input::Zero();  // 1 / sigma^2 per input, 0 where sigma = 0
  std::vector<double> control_terms_;       // control_cost_lambda's term per rollout
  std::vector<Input> weighted_mean_;        // Sigma^-1 mean_i, per step, this iteration
  Input lower_ = Input::Zero();
  Input upper_ = Input::Zero();
  Input default_input_ = Input::Zero();
  std::size_t noise_free_slots_ = 0;
  std::size_t cache_size_ = 0;
  SavitzkyGolay smoother_;

  State x0_;
  double time_ = 0.0;
  bool has_mean_ = false;
  std::uint64_t update_serial_ = 0;  // counts update() calls, never reset (HeldSteps::update)
  std::size_t hold_steps_ = 0;
  std::uint64_t updates_ = 0;
  // The iteration being rolled out, as copy_inputs copies it: its number, its slots of cached
  // sequences [begin, end), whether their costs are known, and a serial counting iterations.
  std::uint64_t phase_iteration_ = 0;
  std::size_t phase_cache_begin_ = 0, phase_cache_end_ = 0;
  bool phase_reuse_cached_costs_ = false;
  std::uint64_t phase_serial_ = 0;

  std::vector<Input> mean_;
  std::vector<Input> smoothed_;  // scratch: the smoother's output
  std::vector<double> costs_;
  std::vector<double> weights_;
  std::vector<std::size_t> order_;
  std::size_t block_size_ = 1;     // rollouts per block (chunk, cost summary, weighted sum)
  std::vector<int> block_owner_;   // worker that drew each block in this iteration
  std::vector<Input> partial_;     // blocks x N: each block's weighted input sums
  std::vector<BlockSums> block_sums_;
  // Each block's weight total and sum of squared weights (assign_weights): apart from
  // block_sums_, so that a worker's blocks write a few shared cache lines, not one each.
  std::vector<std::array<double, 2>> block_weights_;
  double cost_lo_ = 0.0, cost_half_range_ = 0.0, weight_total_ = 1.0;
  // Below this K the block passes run on the caller: forking costs more than it saves.
  static constexpr std::size_t kParallelBlocksMin = 512;
  // for_each_block's chunks per worker: a late worker leaves at most this many to the others.
  static constexpr std::size_t kBlockParts = 4;
  [[nodiscard]] std::size_t block_end(std::size_t b) const {
    return std::min(rollouts_, (b + 1) * block_size_);
  }
  std::vector<Input> cache_inputs_;  // cache_size_ x N
  std::vector<double> cache_costs_;
  bool cache_valid_ = false;
  bool cache_costs_known_ = false;

  std::vector<State> rollout_states_;
  double rollout_cost_ = 0.0;
  std::vector<IterationStats> stats_;
  double update_seconds_ = 0.0;
};

}  // namespace amppi
