// A model and a cost written once, as templates over their scalar type, which the solver runs
// both ways: as a plain Model (the scalar double) and lane-parallel as a BatchModel (Lanes<W>,
// W rollouts per SIMD instruction), with the same results to the bit (see lane_math.hpp).
#pragma once

#include <array>
#include <cstddef>
#include <type_traits>
#include <utility>

#include <Eigen/Core>

#include "amppi/core/lane_math.hpp"
#include "amppi/core/lanes.hpp"

namespace amppi {

/// What a model written once provides (`Dynamics`): its sizes and one step as a template over
/// the containers of its state and input.
/// - `static constexpr int state_size, input_size;`
/// - `template <class X, class U> void step(X& x, const U& u, double dt) const;` x[i] and u[j]
///   are double (X, U the Eigen state and input vectors) or Lanes<W> (std::arrays of them).
///   Write it with `auto` and amppi's math (`using amppi::lane_math::sin;` and likewise cos,
///   clamp, min, max, abs, sqrt, wrap_angle; Vec3/Mat3 of lie/small_geometry.hpp for
///   geometry): no branch on a state or input value, no std::sin.
template <class D>
concept TemplatedDynamics = requires {
  { D::state_size } -> std::convertible_to<int>;
  { D::input_size } -> std::convertible_to<int>;
} && (D::state_size > 0) && (D::input_size > 0) && std::copy_constructible<D> &&
    requires(const D d, Eigen::Matrix<double, D::state_size, 1>& x,
             const Eigen::Matrix<double, D::input_size, 1>& u,
             std::array<Lanes<4>, static_cast<std::size_t>(D::state_size)>& xl,
             const std::array<Lanes<4>, static_cast<std::size_t>(D::input_size)>& ul, double dt) {
      d.step(x, u, dt);
      d.step(xl, ul, dt);
    };

/// The Model (and BatchModel, W lanes) of a TemplatedDynamics: State and Input are Eigen
/// vectors of its sizes; step() runs Dynamics::step on doubles, Batch::step on Lanes<W>.
template <TemplatedDynamics Dynamics, int W = 8>
class TemplatedModel {
 public:
  using State = Eigen::Matrix<double, Dynamics::state_size, 1>;  ///< x
  using Input = Eigen::Matrix<double, Dynamics::input_size, 1>;  ///< u
  static constexpr auto state_size = static_cast<std::size_t>(Dynamics::state_size);  ///< n
  static constexpr auto input_size = static_cast<std::size_t>(Dynamics::input_size);  ///< m

  /// A model of default-constructed dynamics, at x = 0.
  TemplatedModel() = default;
  /// A model of `dynamics`, at x = 0.
  explicit TemplatedModel(Dynamics dynamics) : dynamics_(std::move(dynamics)) {}

  /// Starts a rollout at x.
  void reset(const State& x) { x_ = x; }
  /// One step of dt under u.
  void step(const Input& u, double dt) { dynamics_.step(x_, u, dt); }
  /// The state.
  [[nodiscard]] const State& state() const noexcept { return x_; }
  /// The user's dynamics.
  [[nodiscard]] const Dynamics& dynamics() const noexcept { return dynamics_; }

  /// W rollouts at once, lane l equal to a scalar model under lane l's inputs.
  class Batch {
   public:
    static constexpr int lanes = W;  ///< rollouts per batch
    /// Lane-parallel state: element i holds x[i] of every lane.
    using LaneState = std::array<Lanes<W>, state_size>;
    /// A batch of `model`'s dynamics.
    explicit Batch(const TemplatedModel& model) : dynamics_(model.dynamics_) {}
    /// Every lane starts at x.
    void reset(const State& x) {
      for (std::size_t i = 0; i < state_size; ++i) {
        x_[i] = Lanes<W>::broadcast(x[static_cast<Eigen::Index>(i)]);
      }
    }
    /// Lane l steps under *u[l].
    void step(const std::array<const Input*, W>& u, double dt) {
      u_ = gather(u);
      last_ = u;
      dynamics_.step(x_, u_, dt);
    }
    /// Lane `lane`'s state.
    void read(int lane, State& x) const {
      for (std::size_t i = 0; i < state_size; ++i) {
        x[static_cast<Eigen::Index>(i)] = x_[i].get(lane);
      }
    }
    /// The lane-parallel state (for a TemplatedCost).
    [[nodiscard]] const LaneState& lane_state() const noexcept { return x_; }
    /// The inputs `u` in lanes: those of the last step when `u` is the same array of inputs
    /// (the solver scores each step with the inputs it stepped with), else gathered anew.
    [[nodiscard]] std::array<Lanes<W>, input_size> lane_input(
        const std::array<const Input*, W>& u) const noexcept {
      return u == last_ ? u_ : gather(u);
    }
    /// The inputs of the lanes, element j holding u[j] of every lane.
    [[nodiscard]] static std::array<Lanes<W>, input_size> gather(
        const std::array<const Input*, W>& u) noexcept {
      std::array<Lanes<W>, input_size> ul;
      for (std::size_t j = 0; j < input_size; ++j) {
        ul[j] = Lanes<W>::generate([&](int l) {
          return (*u[static_cast<std::size_t>(l)])[static_cast<Eigen::Index>(j)];
        });
      }
      return ul;
    }

   private:
    Dynamics dynamics_{};
    LaneState x_{};
    std::array<Lanes<W>, input_size> u_{};  // the last step's inputs, in lanes
    std::array<const Input*, W> last_{};    // and where they came from
  };

 private:
  Dynamics dynamics_{};
  State x_ = State::Zero();
};

/// The Cost (and batch cost) of a cost written once (`Terms`):
/// - `template <class X, class U> auto stage(const X& x, const U& u, double t) const;`
/// - `template <class X> auto terminal(const X& x) const;`
/// returning double for the Eigen state and input, Lanes<W> for the lane-parallel ones; the same
/// rules as TemplatedDynamics::step.
template <class Terms>
class TemplatedCost {
 public:
  /// A cost of default-constructed terms.
  TemplatedCost() = default;
  /// A cost of `terms`.
  explicit TemplatedCost(Terms terms) : terms_(std::move(terms)) {}

  /// The stage cost of state x after a step under u begun at t.
  template <class State, class Input>
    requires std::is_base_of_v<Eigen::MatrixBase<State>, State>
  [[nodiscard]] double stage(const State& x, const Input& u, double t) const {
    return terms_.stage(x, u, t);
  }
  /// The terminal cost.
  template <class State>
    requires std::is_base_of_v<Eigen::MatrixBase<State>, State>
  [[nodiscard]] double terminal(const State& x) const {
    return terms_.terminal(x);
  }
  /// Every lane's stage cost, lane l equal to stage(x_l, *u[l], t) to the bit.
  template <class Batch, class Input>
    requires requires { Batch::lanes; }
  [[nodiscard]] std::array<double, static_cast<std::size_t>(Batch::lanes)> stage(
      const Batch& batch, const std::array<const Input*, Batch::lanes>& u, double t) const {
    const auto lanes = terms_.stage(batch.lane_state(), batch.lane_input(u), t);
    std::array<double, static_cast<std::size_t>(Batch::lanes)> out;
    for (int l = 0; l < Batch::lanes; ++l) out[static_cast<std::size_t>(l)] = lanes.get(l);
    return out;
  }
  /// The user's terms.
  [[nodiscard]] const Terms& terms() const noexcept { return terms_; }

 private:
  Terms terms_{};
};

}  // namespace amppi
