// The planner of Fig. 2: MPPI over the closed-loop model, turning each solver update into a
// reference trajectory (pose, twist, acceleration, integrated from a_r) meant for one release.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "amppi/control/reference.hpp"
#include "amppi/control/trajectory.hpp"
#include "amppi/core/solver.hpp"
#include "amppi/runtime/scheduling.hpp"

namespace amppi::runtime {

/// A model whose state carries the impedance controller's reference x_r (eq. 14): what the
/// planner releases is the reference part of its optimal rollout.
template <class M>
concept ReferenceModel = Model<M> && requires(typename M::State x) {
  { x.reference } -> std::convertible_to<ReferenceState>;
};

/// One solver update, ready for release.
template <class M>
struct Plan {
  std::uint64_t sequence = 0;         ///< 1 for the first update
  double start_time = 0.0;            ///< t0: state estimate time, first step of the inputs
  double release_time = 0.0;          ///< the release it was held for (hold_until)
  double optimization_seconds = 0.0;  ///< measured wall-clock time of the update
  double ready_time = 0.0;            ///< when the runtime had it (set by the runtime)
  double cost = 0.0;                  ///< cost of the optimal rollout
  ReferenceTrajectory trajectory;     ///< x_r at t0 + i dt, i = 0..N
  std::vector<typename M::Input> inputs;  ///< a_r of the N steps
  std::vector<typename M::State> states;  ///< the predicted closed loop, x0 first
};

/// MPPI as a control-aware trajectory planner (section IV-D). plan() runs one update from the
/// state estimate x0 at t0, with the hold window up to the release the plan is meant for.
/// set_cost() may be called from another thread; the cost is taken at the next plan().
template <ReferenceModel M, class C>
class Planner {
 public:
  using State = typename M::State;  ///< The model's state x~, holding x_r.
  using Input = typename M::Input;  ///< The model's input a_r.

  /// Builds the solver; throws std::invalid_argument for an invalid `config`.
  Planner(const M& model, const C& cost, const SolverConfig& config)
      : solver_(model, cost, config) {}

  /// The cost the next plan() uses (mode switches, references, weights). Thread-safe.
  void set_cost(const C& cost) {
    std::lock_guard lock(cost_mutex_);
    pending_cost_ = cost;
  }

  /// An edit of the model (Solver::edit_models) that the next plan() applies, on the thread
  /// that plans, before its update; edits queue in the order given. Thread-safe, and the caller
  /// only moves `edit` in: what it builds is built by the planner's thread.
  void edit_model(std::function<void(M&)> edit) {
    std::lock_guard lock(cost_mutex_);
    pending_edits_.push_back(std::move(edit));
  }

  /// One update from x0 at t0, holding the inputs before `release_time` (see Solver::update).
  Plan<M> plan(const State& x0, double t0, double release_time) {
    std::optional<C> cost;
    std::vector<std::function<void(M&)>> edits;
    {
      std::lock_guard lock(cost_mutex_);  // moves only: the controller calls set_cost
      cost = std::exchange(pending_cost_, std::nullopt);
      edits.swap(pending_edits_);
    }
    for (auto& edit : edits) solver_.edit_models(edit);
    if (cost) solver_.set_cost(*cost);
    const auto start = std::chrono::steady_clock::now();
    solver_.update(x0, t0, release_time);
    Plan<M> p;
    p.optimization_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    p.sequence = solver_.updates();
    p.start_time = t0;
    p.release_time = release_time;
    p.cost = solver_.rollout_cost();
    p.inputs = solver_.inputs();
    p.states = solver_.rollout();
    const double dt = solver_.config().dt;
    p.trajectory.reserve(p.states.size());
    for (std::size_t i = 0; i < p.states.size(); ++i) {
      p.trajectory.push_back(t0 + static_cast<double>(i) * dt, p.states[i].reference);
    }
    return p;
  }

  /// Makes the plan the controller really executes the planner's warm start again, after a
  /// newer plan was discarded as late: the next hold window then matches what runs.
  void rewind(const Plan<M>& executing) { rewind(executing.start_time, executing.inputs); }
  /// The same from the executing plan's start time and inputs.
  void rewind(double start_time, std::span<const Input> inputs) {
    solver_.warm_start(start_time, inputs);
  }

  /// The underlying MPPI solver.
  [[nodiscard]] Solver<M, C>& solver() noexcept { return solver_; }
  /// The underlying MPPI solver, const.
  [[nodiscard]] const Solver<M, C>& solver() const noexcept { return solver_; }
  /// The planner step SolverConfig::dt [s].
  [[nodiscard]] double dt() const noexcept { return solver_.config().dt; }

 private:
  Solver<M, C> solver_;
  SharedMutex cost_mutex_;  // guards pending_cost_ and pending_edits_
  std::optional<C> pending_cost_;
  std::vector<std::function<void(M&)>> pending_edits_;
};

}  // namespace amppi::runtime
