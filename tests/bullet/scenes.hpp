// Starting states for the Bullet worlds' tests and benchmarks: the hook behind the door's handle
// (the AM rolled so that the vertical hook reaches behind the vertical bar, or level with the
// hook dropped in behind the bar's top), the hook inside the valve wheel, and random
// reference-acceleration sequences.
#pragma once

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"

namespace amppi::testing {

/// `x` (a world's hover_state()) moved to the pose (attitude, position) and at rest: zero twist,
/// the reference on the pose, the object at 0 and still.
inline InteractionState at_rest(InteractionState x, const Eigen::Matrix3d& attitude,
                                const Eigen::Vector3d& position) {
  x.body.attitude = attitude;
  x.body.position = position;
  x.body.linear_velocity.setZero();
  x.body.angular_velocity.setZero();
  x.reference = ReferenceState{};
  x.reference.position = x.body.position;
  x.reference.attitude = x.body.attitude;
  x.object_angle = 0.0;
  x.object_rate = 0.0;
  return x;
}

/// The AM level in front of the closed door, its rod along -normal (as hover_state()), at rest
/// with the hook tip at `tip` (F_W).
inline InteractionState level_with_tip_at(const DoorWorld& world, const Eigen::Vector3d& tip) {
  const InteractionState hover = world.hover_state(0.0);
  const Eigen::Matrix3d& r_b = hover.body.attitude;
  return at_rest(hover, r_b, tip - r_b * world.params().geometry.end_effector());
}

/// The AM with its rod along -y_O (facing the closed door), rolled by `roll` about the rod so
/// that the hook tilts towards +x_O, its top beside the bar (on the hinge side, clear of it) and
/// its lower end behind the bar, between the bar and the panel. At rest, the reference on it.
///
/// With the default geometry and roll 35 deg: the rod's end is 2 cm from the bar's axis on the
/// hinge side, 3.5 cm in front of the panel's axis plane, and the hook's tip reaches 8.7 mm past
/// the bar's axis, 2 cm below the bar's centre.
inline InteractionState hooked_door_state(const DoorWorld& world,
                                          double roll = 35.0 * std::numbers::pi / 180.0) {
  const DoorParams& d = world.params().object;
  const AerialManipulatorGeometry& g = world.params().geometry;
  const Eigen::Matrix3d r_wo = bullet_detail::heading_rotation(d.heading);
  Eigen::Matrix3d r_ob;  // the body's axes in O
  r_ob.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  r_ob.col(1) = Eigen::Vector3d(std::cos(roll), 0.0, std::sin(roll));
  r_ob.col(2) = Eigen::Vector3d(-std::sin(roll), 0.0, std::cos(roll));
  const Eigen::Vector3d bar = d.handle_bottom_in_door_frame() +
                              Eigen::Vector3d(0.0, 0.0, 0.5 * d.handle_length);
  // The hook's top (the rod's end) in O.
  const Eigen::Vector3d top(bar.x() - 0.02, 0.5 * d.thickness + 0.026, bar.z() + 0.025);
  return at_rest(world.hover_state(), r_wo * r_ob,
                 d.hinge_position + r_wo * (top - g.rod_length * r_ob.col(0)));
}

/// The AM level with its rod along +x_V over the rim, the hook hanging into the wheel between
/// spoke 0 and spoke 1 (at `angle` from spoke 0, 7.5 cm from the axis), its tip 1 cm below the
/// valve plane.
inline InteractionState hooked_valve_state(const ValveWorld& world,
                                           double angle = std::numbers::pi / 3.0) {
  const ValveParams& v = world.params().object;
  const AerialManipulatorGeometry& g = world.params().geometry;
  const Eigen::Matrix3d r_wv = bullet_detail::heading_rotation(v.heading);
  const Eigen::Vector3d tip(0.075 * std::cos(angle), 0.075 * std::sin(angle), -0.01);
  return at_rest(world.hover_state(), r_wv, v.centre + r_wv * (tip - g.end_effector()));
}

/// The door example's grip: the AM level with its rod along -y_O, the hook dropped in behind
/// the bar's top, its tip in the middle of the gap between bar and panel, `depth` below the bar's
/// top (with the default handle: 4.5 mm over the upper standoff, the rod 7.5 mm over the bar).
/// At rest, the reference on it.
inline InteractionState dropped_in_door_state(const DoorWorld& world, double depth = 0.025) {
  const DoorParams& d = world.params().object;
  const Eigen::Vector3d top = d.handle_top_in_door_frame();
  const Eigen::Vector3d tip_in_o(top.x(), top.y() - d.gap_offset(), top.z() - depth);
  return level_with_tip_at(
      world, d.hinge_position + bullet_detail::heading_rotation(d.heading) * tip_in_o);
}

/// hooked_door_state() with the reference moving away from the door (along +y_O) at `speed`:
/// the hook pulls the handle and the door opens.
inline InteractionState pulling_door_state(const DoorWorld& world, double speed = 0.15) {
  InteractionState x = hooked_door_state(world);
  x.reference.linear_velocity =
      bullet_detail::heading_rotation(world.params().object.heading).col(1) * speed;
  return x;
}

/// hooked_valve_state() 12 deg short of spoke 1 with the reference moving tangentially towards
/// it at `speed`: the hook pushes the spoke and the valve turns positively.
inline InteractionState pushing_valve_state(const ValveWorld& world, double speed = 0.3) {
  const double angle = 108.0 * std::numbers::pi / 180.0;
  InteractionState x = hooked_valve_state(world, angle);
  const Eigen::Vector3d tangent(-std::sin(angle), std::cos(angle), 0.0);
  x.reference.linear_velocity =
      bullet_detail::heading_rotation(world.params().object.heading) * tangent * speed;
  return x;
}

/// A reference-acceleration sequence: Gaussian, per axis std 0.5 m/s^2 and 0.87 rad/s^2 (the
/// authors' variances 0.25 and 0.75), clamped to the door's bounds +-2 m/s^2, +-3 rad/s^2.
inline std::vector<Vector6d> random_inputs(unsigned seed, int steps, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Vector6d> u(static_cast<std::size_t>(steps));
  for (Vector6d& a : u) {
    for (int i = 0; i < 6; ++i) {
      const double std_dev = scale * (i < 3 ? 0.5 : 0.87);
      const double bound = i < 3 ? 2.0 : 3.0;
      a[i] = std::clamp(std_dev * normal(rng), -bound, bound);
    }
  }
  return u;
}

/// Whether two states are the same to the last bit (outputs included).
inline bool identical(const InteractionState& a, const InteractionState& b) {
  return a.body.position == b.body.position && a.body.attitude == b.body.attitude &&
         a.body.linear_velocity == b.body.linear_velocity &&
         a.body.angular_velocity == b.body.angular_velocity &&
         a.reference.position == b.reference.position &&
         a.reference.attitude == b.reference.attitude &&
         a.reference.linear_velocity == b.reference.linear_velocity &&
         a.reference.angular_velocity == b.reference.angular_velocity &&
         a.reference.acceleration == b.reference.acceleration &&
         a.object_angle == b.object_angle && a.object_rate == b.object_rate &&
         a.hook_force == b.hook_force && a.hook_contact == b.hook_contact &&
         a.unwanted_contact == b.unwanted_contact && a.end_effector == b.end_effector &&
         a.rod_direction == b.rod_direction && a.object_point == b.object_point &&
         a.object_normal == b.object_normal && a.floor_clearance == b.floor_clearance;
}

}  // namespace amppi::testing
