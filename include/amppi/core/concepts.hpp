// The two plug-in points of the solver: what a Model (a stateful simulator one thread owns) and a
// Cost (the score of what the model did) must provide, and the optional batched forms of both.
// Model and Cost have a static_assert companion that names the missing piece in one line.
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <type_traits>

#include <Eigen/Core>

namespace amppi {

/// An input is a fixed-size Eigen column vector of doubles, so a rollout never allocates.
template <class U>
concept FixedInputVector =
    std::is_base_of_v<Eigen::MatrixBase<U>, U> && std::same_as<typename U::Scalar, double> &&
    (U::ColsAtCompileTime == 1) && (U::RowsAtCompileTime > 0);

/// A Model is a simulator the solver copies once per worker thread.
///
/// Minimum API:
/// - `using State = ...;` any copyable type (the cost reads it);
/// - `using Input = Eigen::Matrix<double, n, 1>;`
/// - `void reset(const State& x)`: start a rollout from x, bit-for-bit repeatably;
/// - `void step(const Input& u, double dt)`: advance one step of dt under u;
/// - `const State& state() const` (or anything convertible to it).
///
/// The copy constructor must build an independent simulator: copies share nothing mutable.
template <class M>
concept Model = std::copy_constructible<M> && requires { typename M::State; typename M::Input; } &&
    std::copyable<typename M::State> && FixedInputVector<typename M::Input> &&
    requires(M m, const M cm, const typename M::State& x, const typename M::Input& u, double dt) {
      m.reset(x);
      m.step(u, dt);
      { cm.state() } -> std::convertible_to<const typename M::State&>;
    };

/// Optional: a Model whose nested `M::Batch` steps `M::Batch::lanes` rollouts at once, one per
/// SIMD lane. The solver then simulates its rollouts in groups of `lanes` and evaluates the cost
/// per lane; a model without one is stepped rollout by rollout.
/// - `static constexpr int lanes`;
/// - `explicit Batch(const M& model)`: the batch of `model`'s parameters;
/// - `void reset(const State& x)`: every lane starts from x;
/// - `void step(const std::array<const Input*, lanes>& u, double dt)`: lane l steps under *u[l];
/// - `void read(int lane, State& x) const`: that lane's state.
/// Lane l's result may depend only on lane l's inputs, never on which lanes it shares a batch
/// with: that keeps the solver's results independent of the thread count.
template <class M>
concept BatchModel = Model<M> && requires {
  typename M::Batch;
  { M::Batch::lanes } -> std::convertible_to<int>;
} && std::constructible_from<typename M::Batch, const M&> &&
    requires(typename M::Batch b, const typename M::Batch cb, const typename M::State& x,
             const std::array<const typename M::Input*, M::Batch::lanes>& u, double dt,
             typename M::State& out) {
      b.reset(x);
      b.step(u, dt);
      cb.read(0, out);
    };

/// Optional: a Model that can save the whole of its simulation mid-rollout and go back to it.
/// In an update with a hold window, every rollout starts with the same held inputs from the
/// same x0; the solver then simulates those steps once per worker and update, saves, and starts
/// each rollout from the save instead of from x0 (the held steps are ceil(hold / dt) of the
/// N: 7 of 66 in the paper's door and valve plans).
/// - `using Snapshot = ...;` default-constructible and copyable;
/// - `bool save(Snapshot& s) const`: writes into s everything a later step() reads (hidden
///   simulator state such as cached contacts included); false when it cannot, in which case
///   the solver rolls out from x0 as a Model without snapshots;
/// - `void restore(const Snapshot& s)`: back to the moment s was saved (by this same model
///   object), after which every step() and state() give, to the bit, what they gave after it.
/// The solver's results are bit-identical with and without the capability.
template <class M>
concept SnapshotModel = Model<M> && std::default_initializable<typename M::Snapshot> &&
    std::copyable<typename M::Snapshot> &&
    requires(M m, const M cm, typename M::Snapshot& out, const typename M::Snapshot& in) {
      { cm.save(out) } -> std::same_as<bool>;
      m.restore(in);
    };

/// A Cost scores a model's rollout: the sum of `stage(x, u, t)` over the steps (x after the
/// step, u the input applied, t the time at the start of the step) plus `terminal(x_N)`.
/// References, weights and modes live in the cost; the solver copies it at each update.
template <class C, class M>
concept CostFor = std::copy_constructible<C> &&
    requires(const C c, const typename M::State& x, const typename M::Input& u, double t) {
      { c.stage(x, u, t) } -> std::convertible_to<double>;
      { c.terminal(x) } -> std::convertible_to<double>;
    };

/// Optional: a Cost that scores every lane of a BatchModel's batch at once,
/// - `std::array<double, lanes> stage(const M::Batch& b, const std::array<const Input*, lanes>& u,
///   double t) const`, lane l equal to `stage(x_l, *u[l], t)` with x_l lane l's state (what
///   `b.read(l, x_l)` gives), to the bit.
/// The solver then reads a lane's state only to record it, and evaluates the cost in the batch's
/// own layout (lane arithmetic instead of one copy of the state per lane and step).
template <class C, class M>
concept BatchCostFor = BatchModel<M> && CostFor<C, M> &&
    requires(const C c, const typename M::Batch& b,
             const std::array<const typename M::Input*, M::Batch::lanes>& u, double t) {
      {
        c.stage(b, u, t)
        } -> std::same_as<std::array<double, static_cast<std::size_t>(M::Batch::lanes)>>;
    };

namespace detail {

/// Checks a Model piece by piece so that the first missing requirement is the one reported.
template <class M>
constexpr bool check_model() {
  static_assert(requires { typename M::State; }, "amppi: a Model needs a nested type `State`");
  static_assert(requires { typename M::Input; }, "amppi: a Model needs a nested type `Input`");
  if constexpr (requires {
                  typename M::State;
                  typename M::Input;
                }) {
    static_assert(FixedInputVector<typename M::Input>,
                  "amppi: Model::Input must be a fixed-size Eigen column vector of double, "
                  "e.g. Eigen::Matrix<double, 2, 1>");
    static_assert(std::copyable<typename M::State>, "amppi: Model::State must be copyable");
    static_assert(std::copy_constructible<M>,
                  "amppi: a Model must be copy constructible (the solver copies it per thread)");
    static_assert(requires(M m, const typename M::State& x) { m.reset(x); },
                  "amppi: a Model needs `void reset(const State&)`");
    static_assert(requires(M m, const typename M::Input& u, double dt) { m.step(u, dt); },
                  "amppi: a Model needs `void step(const Input&, double dt)`");
    static_assert(
        requires(const M cm) {
          { cm.state() } -> std::convertible_to<const typename M::State&>;
        },
        "amppi: a Model needs `const State& state() const`");
  }
  return true;
}

/// Checks a Cost for a Model piece by piece, reporting the first missing requirement.
template <class C, class M>
constexpr bool check_cost() {
  static_assert(std::copy_constructible<C>,
                "amppi: a Cost must be copy constructible (the solver copies it per thread)");
  static_assert(
      requires(const C c, const typename M::State& x, const typename M::Input& u, double t) {
        { c.stage(x, u, t) } -> std::convertible_to<double>;
      },
      "amppi: a Cost needs `double stage(const State&, const Input&, double t) const`");
  static_assert(
      requires(const C c, const typename M::State& x) {
        { c.terminal(x) } -> std::convertible_to<double>;
      },
      "amppi: a Cost needs `double terminal(const State&) const`");
  return true;
}

}  // namespace detail
}  // namespace amppi
