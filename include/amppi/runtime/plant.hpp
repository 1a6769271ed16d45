// What the runtime drives as the "real" system: the Plant concept, and a free-flying rigid-body
// plant (eqs. 1-4) for free-flight runs and tests.
#pragma once

#include <concepts>

#include <Eigen/Core>

#include "amppi/control/rigid_body.hpp"
#include "amppi/control/types.hpp"
#include "amppi/models/free_flight.hpp"

namespace amppi::runtime {

/// The real system the controller acts on, stepped at the plant rate.
///
/// Minimum API:
/// - `void step(const Vector6d& w_c, double dt)`: advance under the command wrench w_c
///   ([force; torque] in F_B), held over dt;
/// - `void set_disturbance(const Eigen::Vector3d& f)`: an external force on the end-effector,
///   in F_W, acting from now on (zero: none);
/// - `const RigidBodyState& body() const`: the AM's state;
/// - `State estimate() const`: the planner's state as measured now; the runtime overwrites its
///   `reference` with the reference the controller tracks.
template <class P, class State>
concept Plant = requires(P p, const P cp, const Vector6d& w, double dt, const Eigen::Vector3d& f) {
  p.step(w, dt);
  p.set_disturbance(f);
  { cp.body() } -> std::convertible_to<RigidBodyState>;
  { cp.estimate() } -> std::convertible_to<State>;
};

/// A free-flying AM (eqs. 1-4) with a rigid end-effector at `end_effector` in F_B, where a
/// disturbance force acts (as the paper's stick pushes the hook).
class FreeFlightPlant {
 public:
  /// Body parameters and the end-effector position in F_B [m]. Throws std::invalid_argument for
  /// invalid `params`. Starts at rest at the origin with no disturbance.
  explicit FreeFlightPlant(const RigidBodyParams& params = {},
                           const Eigen::Vector3d& end_effector = Eigen::Vector3d(0.6, 0.0, -0.05))
      : body_model_(params), end_effector_(end_effector) {}

  /// Sets the state to x (the disturbance is kept).
  void reset(const RigidBodyState& x) { state_ = x; }

  /// Advances by dt under the command wrench w_c ([force; torque] in F_B) and the disturbance,
  /// both held over dt.
  void step(const Vector6d& w_c, double dt) {
    // A force f at the end-effector is the body wrench [R^T f; p_ee x R^T f].
    const Eigen::Vector3d f_body = state_.attitude.transpose() * disturbance_;
    Vector6d w_ext;
    w_ext << f_body, end_effector_.cross(f_body);
    body_model_.integrate(state_, w_c, w_ext, dt);
  }

  /// A force on the end-effector, in F_W [N], acting from now on (zero: none).
  void set_disturbance(const Eigen::Vector3d& force_world) { disturbance_ = force_world; }
  /// The AM's state.
  [[nodiscard]] const RigidBodyState& body() const { return state_; }
  /// The exact state, with a default reference (the runtime overwrites it).
  [[nodiscard]] FreeFlightState estimate() const { return FreeFlightState{state_, {}}; }
  /// The end-effector position in F_W [m].
  [[nodiscard]] Eigen::Vector3d end_effector_position() const {
    return state_.position + state_.attitude * end_effector_;
  }

 private:
  RigidBody body_model_;
  Eigen::Vector3d end_effector_;
  RigidBodyState state_;
  Eigen::Vector3d disturbance_ = Eigen::Vector3d::Zero();
};

}  // namespace amppi::runtime
