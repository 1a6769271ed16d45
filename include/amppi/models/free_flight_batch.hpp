// FreeFlightModel::Batch: the closed-loop free-flight step of eqs. (14)-(15) for W rollouts at
// once, one rollout per SIMD lane; the solver uses it in place of W scalar models.
//
// It holds no equation of its own: its step is FreeFlightModel's templated step at
// T = Lanes<4>, the same template that FreeFlightModel::step runs on doubles (eq. 10 in
// ImpedanceController::wrench, eqs. 1-4 in RigidBody::integrate, eqs. 12-13 in
// ReferenceIntegrator::step, so3::exp, all on Vec3/Mat3 of amppi/lie/small_geometry.hpp). Without
// fused multiply-adds (the portable x86-64 build) a lane gives the scalar model's result to the
// bit; where the compiler contracts a * b + c into one instruction the two may differ in the last
// bits. tests/models/free_flight_batch_test.cpp checks it.
#pragma once

#include <array>
#include <cstddef>

#include <Eigen/Core>

#include "amppi/core/lanes.hpp"
#include "amppi/core/target_clones.hpp"
#include "amppi/lie/small_geometry.hpp"
#include "amppi/models/free_flight.hpp"

// The batched step is compiled for AVX2 and for the baseline in a portable build
// (AMPPI_TARGET_CLONES, amppi/core/target_clones.hpp). Measured here: ~105 ns per rollout-step
// against ~370 for the scalar model (BM_FreeFlightBatchStep, BM_FreeFlightStep/4).

namespace amppi {

/// W free-flight models stepped together, lane l under its own a_r (see the file comment).
/// Satisfies the solver's BatchModel contract: reset(x) starts every lane at x, step(u, dt)
/// advances lane l under *u[l], read(l, x) writes lane l's state.
class FreeFlightModel::Batch {
 public:
  /// Rollouts per batch: four doubles, one AVX2 register (see AMPPI_TARGET_CLONES).
  static constexpr int lanes = 4;
  using State = FreeFlightModel::State;  ///< One lane's state, as the scalar model's.
  using Input = FreeFlightModel::Input;  ///< One lane's input a_r.

  /// A batch with `model`'s parameters and external wrench.
  explicit Batch(const FreeFlightModel& model) : model_(model) {}

  /// Every lane starts from x, exactly.
  void reset(const State& x) {
    for (int l = 0; l < lanes; ++l) {
      set_lane(x_.body, l, x.body);
      set_lane(x_.reference, l, x.reference);
    }
  }

  /// One planner step of length dt, lane l under *a_r[l] (eq. 15; FreeFlightModel::step).
  AMPPI_TARGET_CLONES void step(const std::array<const Input*, lanes>& a_r, double dt) {
    Vec6<L> a;
    for (int i = 0; i < 6; ++i) {
      for (int l = 0; l < lanes; ++l) at(a, i).set(l, (*a_r[static_cast<std::size_t>(l)])[i]);
    }
    // No estimate term: with the scalar model's zero estimate it would only turn a -0 entry of
    // w_c into +0, which adding the external wrench (+0 by default) does anyway.
    model_.step(x_, a, dt, nullptr, nullptr);
  }

  /// Lane l's state x~.
  void read(int l, State& x) const {
    read_lane(x_.body, l, x.body);
    read_lane(x_.reference, l, x.reference);
  }

  /// A 3-vector with one rollout per lane (component c of lane l: `c.get(l)`).
  using LaneVector3 = Vec3<Lanes<lanes>>;
  /// A 3x3 matrix with one rollout per lane: entry (i, j) of lane l is `m(i, j).get(l)`.
  using LaneMatrix3 = Mat3<Lanes<lanes>>;

  /// The AM's position r in F_W, every lane (what read() copies into x.body.position). For
  /// costs that evaluate the lanes in place (BatchCostFor).
  const LaneVector3& position() const { return x_.body.position; }
  /// The AM's attitude R_B, body to world, every lane.
  const LaneMatrix3& attitude() const { return x_.body.attitude; }
  /// The AM's linear velocity v in F_B, every lane.
  const LaneVector3& linear_velocity() const { return x_.body.linear_velocity; }
  /// The AM's body rate omega in F_B, every lane.
  const LaneVector3& angular_velocity() const { return x_.body.angular_velocity; }

 private:
  using L = Lanes<lanes>;

  FreeFlightModel model_;  // the parameters, controller, body and external wrench
  FreeFlightStateOf<L> x_{};
};

}  // namespace amppi
