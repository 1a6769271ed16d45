// InteractionState: the state of the Bullet door and valve worlds, the augmented x~ of eq. (14)
// plus what the interaction costs read. Kept free of Bullet so that costs/interaction.hpp,
// which only reads it, needs no physics engine.
#pragma once

#include <cmath>

#include <Eigen/Core>

#include "amppi/control/reference.hpp"
#include "amppi/control/rigid_body.hpp"

namespace amppi {

/// The augmented state of eq. (14) in a Bullet world, and the quantities the interaction costs
/// read. reset() uses `body`, `reference`, `object_angle` and `object_rate`; every other field is
/// an output that the model recomputes.
struct InteractionState {
  RigidBodyState body;       ///< x: the AM (velocities in F_B)
  ReferenceState reference;  ///< x_r: what the impedance controller tracks
  double object_angle = 0.0; ///< o [rad]: door angle (0 = closed, opening positive) or valve angle
  double object_rate = 0.0;  ///< do/dt [rad/s]

  /// f_i of eq. (20): the force the hook exerted on the object, in F_W [N], averaged over the
  /// last step (the solver's contact impulses on the hook, summed, divided by dt).
  Eigen::Vector3d hook_force = Eigen::Vector3d::Zero();
  bool hook_contact = false;      ///< the hook touched the object during the last step
  /// The platform or the rod touched the object, or any part of the AM touched the floor,
  /// during the last step: platform_contact || rod_contact || floor_contact.
  bool unwanted_contact = false;
  bool platform_contact = false;  ///< the platform touched the object during the last step
  bool rod_contact = false;       ///< the rod touched the object during the last step
  bool floor_contact = false;     ///< any part of the AM touched the floor during the last step
  /// The smallest gap between the AM's platform or rod and the object during the last step
  /// [m]: 0 while they touch; gaps wider than the physics engine's contact threshold
  /// (kClearanceHorizon) read as that threshold. Bullet reports a gap only for the contact
  /// points it keeps, and a pair's points appear at a touch: a probe that held the parts
  /// apart read no gap before the first touch, so this reads gaps mostly in the steps around
  /// a touch. UnwantedContactCost's margin reads it.
  double unwanted_clearance = kClearanceHorizon;

  /// How far unwanted_clearance sees: the physics engine reports contact points up to this gap
  /// (Bullet's default contact breaking threshold) [m].
  static constexpr double kClearanceHorizon = 0.02;

  Eigen::Vector3d end_effector = Eigen::Vector3d::Zero();   ///< r_EE of eq. (19): hook tip, F_W
  Eigen::Vector3d rod_direction = Eigen::Vector3d::UnitX(); ///< unit vector O_B -> hook (x_B), F_W
  /// r_o of eq. (19): the point of the handle bar's axis (door) or of the rim's centre line
  /// (valve) closest to r_EE, F_W.
  Eigen::Vector3d object_point = Eigen::Vector3d::Zero();
  /// Door: unit normal of the panel's handle side, F_W (eq. 21's surface normal). Valve: its
  /// rotation axis.
  Eigen::Vector3d object_normal = Eigen::Vector3d::UnitY();
  /// d r_o / d o: how the object's point r_o moves per radian of o, F_W [m/rad] (its direction
  /// is the one in which pushing at r_o turns the object towards larger o).
  Eigen::Vector3d object_motion = Eigen::Vector3d::Zero();
  double floor_clearance = 0.0;  ///< height of the AM's lowest point above the floor plane [m]

  /// False once the simulation broke down (the solver gives such rollouts weight 0).
  bool all_finite() const {
    return body.position.allFinite() && body.attitude.allFinite() &&
           body.linear_velocity.allFinite() && body.angular_velocity.allFinite() &&
           reference.position.allFinite() && reference.attitude.allFinite() &&
           reference.linear_velocity.allFinite() && reference.angular_velocity.allFinite() &&
           std::isfinite(object_angle) && std::isfinite(object_rate) && hook_force.allFinite();
  }
};

}  // namespace amppi
