// The object's breakaway learnt from the plant: a joint that held the hook's torque without
// turning has at least that much Coulomb friction. ResistanceEstimator watches the estimate the
// controller sees and, when the plant's joint held more than the planner's model says it can,
// gives the friction the model should take; run_task hands the planner the stiffer model
// (InteractionTask::learn_resistance). It only ever raises the model's friction, and only on
// evidence the model's own value contradicts, so an exact model is never changed.
#pragma once

#include <cmath>
#include <concepts>
#include <limits>
#include <optional>
#include <utility>

#include <Eigen/Core>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/interaction_state.hpp"
#include "amppi/bullet/valve.hpp"
#include "amppi/control/detail/validation.hpp"

namespace amppi {

/// How ResistanceEstimator reads the plant.
struct ResistanceEstimateSettings {
  /// One observation: the object held still under the hook for this long [s].
  double window = 0.3;
  /// |do/dt| below this counts as still [rad/s].
  double still_rate = 0.02;
  /// An observation above the model's friction by more than this fraction raises the model's
  /// friction to this fraction above the observation (the held torque is a lower bound of the
  /// breakaway, and the push must exceed it).
  double tolerance = 0.1;
  /// Not within this of a joint limit, where the stop, not the friction, holds the torque [rad].
  double limit_margin = 0.035;

  /// Throws std::invalid_argument naming the first field that is not positive and finite.
  void validate() const {
    for (const auto& [field, value] :
         {std::pair{"window", window}, std::pair{"still_rate", still_rate},
          std::pair{"tolerance", tolerance}, std::pair{"limit_margin", limit_margin}}) {
      detail::require_positive("ResistanceEstimateSettings", field, value);
    }
  }
};

/// The Coulomb friction of `object`'s joint [N m] (DoorParams::hinge_friction).
inline double joint_friction(const DoorParams& object) { return object.hinge_friction; }
/// Sets the Coulomb friction of `object`'s joint [N m].
inline void set_joint_friction(DoorParams& object, double f) { object.hinge_friction = f; }
/// A point on the joint's axis (vertical), F_W.
inline Eigen::Vector3d joint_origin(const DoorParams& object) { return object.hinge_position; }
/// The joint's limits on o [rad]: closed and max_angle.
inline std::pair<double, double> joint_limits(const DoorParams& object) {
  return {0.0, object.max_angle};
}

/// The Coulomb friction of `object`'s joint [N m] (ValveParams::friction).
inline double joint_friction(const ValveParams& object) { return object.friction; }
/// Sets the Coulomb friction of `object`'s joint [N m].
inline void set_joint_friction(ValveParams& object, double f) { object.friction = f; }
/// A point on the joint's axis (vertical), F_W.
inline Eigen::Vector3d joint_origin(const ValveParams& object) { return object.centre; }
/// The joint's limits on o [rad]: none.
inline std::pair<double, double> joint_limits(const ValveParams& /*object*/) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  return {-inf, inf};
}

/// An object whose joint friction ResistanceEstimator can learn: joint_friction,
/// set_joint_friction, joint_origin and joint_limits for its parameters, found by
/// argument-dependent lookup (DoorParams and ValveParams have them; a user's object adds its
/// own next to its parameters).
template <class P>
concept LearnableJoint = requires(P& p, const P& cp, double f) {
  { joint_friction(cp) } -> std::convertible_to<double>;
  set_joint_friction(p, f);
  { joint_origin(cp) } -> std::convertible_to<Eigen::Vector3d>;
  { joint_limits(cp) } -> std::convertible_to<std::pair<double, double>>;
};

/// Learns a lower bound of the plant joint's breakaway from the estimate (see the file comment).
class ResistanceEstimator {
 public:
  /// For a vertical joint axis through `axis_point` (F_W), with the model's friction
  /// `friction` [N m] and joint limits [lower, upper] on o. Throws std::invalid_argument for
  /// invalid settings or a negative or non-finite friction.
  ResistanceEstimator(const Eigen::Vector3d& axis_point, double friction,
                      std::pair<double, double> limits, const ResistanceEstimateSettings& s = {})
      : axis_point_(axis_point), friction_(friction), limits_(limits), settings_(s) {
    settings_.validate();
    detail::require_finite("ResistanceEstimator", "axis_point", axis_point);
    detail::require_non_negative("ResistanceEstimator", "friction", friction);
    // Infinite limits are a joint without stops (a valve); NaN or reversed ones are a mistake.
    if (std::isnan(limits.first) || std::isnan(limits.second) ||
        !(limits.first < limits.second)) {
      detail::fail_parameter("ResistanceEstimator", "limits",
                             "[" + detail::to_text(limits.first) + ", " +
                                 detail::to_text(limits.second) + "]",
                             "lower < upper, each a number or infinite");
    }
  }

  /// The torque about the joint's (vertical) axis that the hook's force on the object applies,
  /// positive towards increasing o (the sense of x.object_motion) [N m]; 0 when x.object_motion
  /// does not say a sense.
  [[nodiscard]] static double hook_torque(const InteractionState& x,
                                          const Eigen::Vector3d& axis_point) {
    const Eigen::Vector3d lever_o = x.object_point - axis_point;
    const double sense = lever_o.x() * x.object_motion.y() - lever_o.y() * x.object_motion.x();
    if (sense == 0.0) return 0.0;
    const Eigen::Vector3d lever = x.end_effector - axis_point;
    const double torque = lever.x() * x.hook_force.y() - lever.y() * x.hook_force.x();
    return sense > 0.0 ? torque : -torque;
  }

  /// One controller period of `dt` seconds with estimate x and the object reference o*. Returns
  /// the model's new friction when this period completed an observation that raised it.
  std::optional<double> observe(const InteractionState& x, double object_reference, double dt) {
    const double o = x.object_angle;
    const double torque = hook_torque(x, axis_point_);
    const bool towards_reference = torque * (object_reference - o) > 0.0;
    const bool held = x.hook_contact && !x.unwanted_contact &&
                      std::abs(x.object_rate) < settings_.still_rate && towards_reference &&
                      o > limits_.first + settings_.limit_margin &&
                      o < limits_.second - settings_.limit_margin;
    if (!held || !(dt > 0.0) || !std::isfinite(torque)) {
      held_time_ = 0.0;
      held_impulse_ = 0.0;
      return std::nullopt;
    }
    held_time_ += dt;
    held_impulse_ += std::abs(torque) * dt;
    if (held_time_ < settings_.window) return std::nullopt;
    const double observed = held_impulse_ / held_time_;  // the mean torque held
    held_time_ = 0.0;
    held_impulse_ = 0.0;
    if (!(observed > friction_ * (1.0 + settings_.tolerance))) return std::nullopt;
    friction_ = observed * (1.0 + settings_.tolerance);
    ++raises_;
    return friction_;
  }

  /// The friction the model takes now [N m].
  [[nodiscard]] double friction() const noexcept { return friction_; }
  /// How many observations raised it.
  [[nodiscard]] int raises() const noexcept { return raises_; }

 private:
  Eigen::Vector3d axis_point_;
  double friction_;
  std::pair<double, double> limits_;
  ResistanceEstimateSettings settings_;
  double held_time_ = 0.0;
  double held_impulse_ = 0.0;
  int raises_ = 0;
};

}  // namespace amppi
