// The closed-loop free-flight model of eqs. (14)-(15): the AM under the impedance controller,
// driven only by the reference acceleration a_r; the Model the solver rolls out in free flight.
// Its step is written once over the scalar type: FreeFlightModel::step runs it on doubles,
// FreeFlightModel::Batch (free_flight_batch.hpp) on Lanes<4>, four rollouts at once.
#pragma once

#include <type_traits>

#include <Eigen/Core>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/impedance.hpp"
#include "amppi/control/reference.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/control/types.hpp"
#include "amppi/core/lanes.hpp"
#include "amppi/lie/small_geometry.hpp"

namespace amppi {

/// The augmented state x~ = [x, x_r] of eq. (14) without an object (free flight).
struct FreeFlightState {
  RigidBodyState body;       ///< x: the AM
  ReferenceState reference;  ///< x_r: what the impedance controller tracks

  /// Whether every entry is finite (the solver drops rollouts whose state is not).
  bool all_finite() const { return body.all_finite() && reference.all_finite(); }
};

/// FreeFlightState over a scalar type T: double, or Lanes<W> for W rollouts at once.
template <class T>
struct FreeFlightStateOf {
  RigidBodyStateOf<T> body;       ///< x: the AM
  ReferenceStateOf<T> reference;  ///< x_r: what the impedance controller tracks
};

/// x as a FreeFlightStateOf<double>.
AMPPI_LANES_INLINE FreeFlightStateOf<double> state_of(const FreeFlightState& x) {
  return {state_of(x.body), state_of(x.reference)};
}
/// Writes s into x.
AMPPI_LANES_INLINE void assign(FreeFlightState& x, const FreeFlightStateOf<double>& s) {
  assign(x.body, s.body);
  assign(x.reference, s.reference);
}

/// Parameters of FreeFlightModel: the body, the impedance controller and its rate.
struct FreeFlightParams {
  RigidBodyParams body;  ///< Mass, inertia, gravity of the AM (Table I).
  /// Note: J_v is not derived from `body`; use ImpedanceParams::paper(body) for J_v = J.
  ImpedanceParams impedance = ImpedanceParams::paper();
  /// Controller periods per planner step: the wrench is recomputed (and held) this many times in
  /// one step(). 15 ms / 4 = 3.75 ms, close to the paper's r_c = 250 Hz.
  int controller_substeps = 4;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    body.validate();
    impedance.validate();
    if (controller_substeps < 1) {
      detail::fail_parameter("FreeFlightParams", "controller_substeps",
                             detail::to_text(controller_substeps), "at least 1");
    }
  }
};

/// Eq. (15) discretised as the real loop runs it: in each controller period h = dt / substeps
/// the controller reads x and x_r, computes w_c by eq. (10) and holds it while the rigid body
/// (eqs. 1-4) and the reference (eqs. 12-13, a_r held over the whole step) advance by h.
/// An optional constant external wrench (in F_B) acts on the body; the controller does not know it.
class FreeFlightModel {
 public:
  /// x~ = [x, x_r] of eq. (14).
  using State = FreeFlightState;
  using Input = Vector6d;  ///< a_r = [linear in F_W; angular in the reference body frame]

  /// Throws std::invalid_argument for invalid parameters (FreeFlightParams::validate).
  /// The state starts at rest at the origin, reference alike.
  explicit FreeFlightModel(const FreeFlightParams& params = {})
      : params_((params.validate(), params)),
        body_(params.body),
        controller_(params.body, params.impedance) {}

  /// Starts from x, exactly.
  void reset(const State& x) {
    state_ = x;
    last_wrench_.setZero();
  }

  /// One planner step of length dt under a_r (eq. 15).
  void step(const Input& a_r, double dt) {
    FreeFlightStateOf<double> x = state_of(state_);
    Vec6<double> w_c{};  // overwritten: there is at least one period
    // The zero estimate, as ImpedanceController::wrench adds it by default (a -0 entry of the
    // last wrench reads +0).
    static const Vector6d no_estimate = Vector6d::Zero();
    step(x, vec6(a_r), dt, &no_estimate, &w_c);
    assign(state_, x);
    last_wrench_ = to_eigen(w_c);
  }

  /// step() on a state of T (double, or Lanes<W>: every lane under its own a_r): the one
  /// implementation of eq. (15), which the overload above runs with T = double and
  /// FreeFlightModel::Batch with T = Lanes<4>. `w_ext_estimate` goes to
  /// ImpedanceController::wrench; `last_wrench`, if not null, receives the last period's w_c.
  template <GeometryScalar T>
  AMPPI_LANES_INLINE void step(FreeFlightStateOf<T>& x, const Vec6<T>& a_r, double dt,
                               const Vector6d* w_ext_estimate,
                               std::type_identity_t<Vec6<T>>* last_wrench) const {
    const double h = dt / params_.controller_substeps;
    x.reference.acceleration = a_r;  // the feedforward of the coming periods
    for (int k = 0; k < params_.controller_substeps; ++k) {
      const Vec6<T> w_c = controller_.wrench(x.body, x.reference, w_ext_estimate);
      body_.integrate(x.body, w_c, external_wrench_, h);
      ReferenceIntegrator::step(x.reference, x.reference.acceleration, h);
      if (last_wrench) *last_wrench = w_c;
    }
  }

  /// The current state x~.
  const State& state() const { return state_; }

  /// The command wrench of the last controller period, [force; torque] in F_B.
  const Vector6d& last_wrench() const { return last_wrench_; }

  /// A constant external wrench in F_B acting on the body from now on (a disturbance the
  /// controller does not estimate); zero by default.
  void set_external_wrench(const Vector6d& w_ext) { external_wrench_ = w_ext; }

  /// The parameters given at construction.
  const FreeFlightParams& params() const { return params_; }
  /// The impedance controller of eq. (10) run in every controller period.
  const ImpedanceController& controller() const { return controller_; }
  /// The rigid body of eqs. (1)-(4) that step() integrates.
  const RigidBody& body() const { return body_; }

  /// Four of these models stepped at once, one per SIMD lane (free_flight_batch.hpp); the
  /// solver uses it for its rollouts (BatchModel).
  class Batch;

 private:
  FreeFlightParams params_;
  RigidBody body_;
  ImpedanceController controller_;
  State state_;
  Vector6d last_wrench_ = Vector6d::Zero();
  Vector6d external_wrench_ = Vector6d::Zero();
};

}  // namespace amppi

#include "amppi/models/free_flight_batch.hpp"  // FreeFlightModel::Batch
