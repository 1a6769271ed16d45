// The door world: hinge limits, friction and damping, the hook pulling the handle open, the
// contact force's direction and (in a static push) magnitude, the unwanted-contact flag, and
// placement.
#include <algorithm>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "scenes.hpp"

namespace amppi {
namespace {

constexpr double kDt = 0.015;

/// A door-only scene: the AM hovering 1 m away, the door at `angle` turning at `rate`.
InteractionState door_alone(const DoorWorld& w, double angle, double rate) {
  InteractionState x = w.hover_state(1.0);
  x.object_angle = angle;
  x.object_rate = rate;
  return x;
}

TEST(DoorWorld, StaysWithinItsLimitsWhenThrownAgainstThem) {
  DoorWorldParams p;
  p.object.hinge_friction = 0.0;
  p.object.hinge_damping = 0.0;
  DoorWorld world(p);
  const double max = p.object.max_angle;
  // Thrown open at 3 rad/s from 1.2 rad, then shut at 3 rad/s from 0.4 rad.
  for (const auto& [start, rate] : {std::pair{1.2, 3.0}, std::pair{0.4, -3.0}}) {
    world.reset(door_alone(world, start, rate));
    double lowest = start, highest = start;
    for (int i = 0; i < 100; ++i) {
      world.step(Vector6d::Zero(), kDt);
      lowest = std::min(lowest, world.state().object_angle);
      highest = std::max(highest, world.state().object_angle);
    }
    // The limits are speculative: the door arrives at the stop within 1 mrad and stays there.
    EXPECT_GE(lowest, -1e-3);
    EXPECT_LE(highest, max + 1e-3);
    EXPECT_NEAR(world.state().object_angle, rate > 0 ? max : 0.0, 1e-3);
    EXPECT_NEAR(world.state().object_rate, 0.0, 1e-6) << "no bounce";
  }
}

TEST(DoorWorld, HingeFrictionAndDampingDecelerateAsModelled) {
  DoorWorldParams p;
  p.object.hinge_friction = 0.2;  // N m
  p.object.hinge_damping = 0.3;   // N m s / rad
  DoorWorld world(p);
  const double inertia = p.object.mass * (p.object.width * p.object.width / 3.0 +
                                          p.object.thickness * p.object.thickness / 12.0);
  world.reset(door_alone(world, 0.2, 1.5));
  // I dw/dt = -friction - damping w, integrated at the model's 3.75 ms.
  double angle = 0.2, rate = 1.5;
  const double h = kDt / world.params().physics.controller_substeps;
  for (int i = 0; i < 40; ++i) {
    world.step(Vector6d::Zero(), kDt);
    for (int k = 0; k < world.params().physics.controller_substeps && rate > 0.0; ++k) {
      rate = std::max(0.0, rate + h * (-p.object.hinge_friction - p.object.hinge_damping * rate) /
                                      inertia);
      angle += h * rate;
    }
  }
  EXPECT_NEAR(world.state().object_rate, rate, 1e-3);
  EXPECT_NEAR(world.state().object_angle, angle, 1e-3);
  EXPECT_LT(world.state().object_rate, 1.0);
}

TEST(DoorWorld, HookBehindTheHandlePulledAwayOpensTheDoor) {
  DoorWorld world;
  const InteractionState x0 = testing::pulling_door_state(world);
  world.reset(x0);
  // The hook starts behind the bar, 1.7 cm short of touching it, and clear of everything.
  EXPECT_LT((x0.end_effector - x0.object_point).norm(), 0.035);
  EXPECT_FALSE(world.state().hook_contact);
  int contact_steps = 0;
  for (int i = 0; i < 150; ++i) {
    world.step(Vector6d::Zero(), kDt);
    const InteractionState& x = world.state();
    if (!x.hook_contact) continue;
    ++contact_steps;
    // The force on the handle points along the direction the handle moves as the door opens:
    // the tangent of its circle about the hinge, z_W x (handle - hinge).
    const Eigen::Vector3d radial = x.object_point - world.params().object.hinge_position;
    const Eigen::Vector3d opening = Eigen::Vector3d::UnitZ().cross(radial).normalized();
    if (x.hook_force.norm() > 0.5) {
      EXPECT_GT(x.hook_force.dot(opening), 0.8 * x.hook_force.norm()) << "step " << i;
    }
    EXPECT_LT(x.hook_force.norm(), 20.0);
  }
  EXPECT_GT(contact_steps, 100);
  EXPECT_GT(world.state().object_angle, 0.3);   // about 17 deg in 2.25 s
  EXPECT_GT(world.state().object_rate, 0.05);
  // The hook stayed engaged: still within eq. (19)'s d_min = 3 cm of the handle.
  EXPECT_LT((world.state().end_effector - world.state().object_point).norm(), 0.03);
}

/// `x` reflected in the door's x_O = 0 plane (the panel's hinge side to the other side): the
/// state of the mirror image of the scene, for a door hinged on the other side.
InteractionState mirrored_in_door_frame(InteractionState x, const DoorParams& d) {
  const Eigen::Matrix3d r_wo = bullet_detail::heading_rotation(d.heading);
  const Eigen::Matrix3d m = r_wo * Eigen::Vector3d(-1.0, 1.0, 1.0).asDiagonal() * r_wo.transpose();
  const auto reflect_point = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(d.hinge_position + m * (p - d.hinge_position));
  };
  // The reflected AM has its rod and z_B reflected and y_B reversed (a rotation again: the AM
  // is symmetric in y_B). The state is at rest but for the reference's linear velocity.
  x.body.position = reflect_point(x.body.position);
  x.body.attitude = m * x.body.attitude * Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  x.reference.position = reflect_point(x.reference.position);
  x.reference.attitude = m * x.reference.attitude * Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  x.reference.linear_velocity = m * x.reference.linear_velocity;
  return x;
}

TEST(DoorWorld, LeftHingedDoorIsTheMirrorImageAndOpensTheSameWay) {
  DoorWorldParams right;
  DoorWorldParams left;  // (not a copy of right: GCC bug 80635 misfires on it)
  left.object.hinge_side = DoorParams::HingeSide::left;
  DoorWorld right_world(right), left_world(left);
  // Closed, the left door's handle is the right one's reflected in the hinge's plane.
  const Eigen::Vector3d hinge = right.object.hinge_position;
  const Eigen::Vector3d r = right_world.object().handle_top() - hinge;
  const Eigen::Vector3d l = left_world.object().handle_top() - hinge;
  EXPECT_NEAR(l.x(), -r.x(), 1e-12);
  EXPECT_NEAR(l.y(), r.y(), 1e-12);
  EXPECT_NEAR(l.z(), r.z(), 1e-12);
  EXPECT_TRUE(left_world.object().normal().isApprox(right_world.object().normal(), 1e-12));
  // The same pull, reflected: both doors open (o_d > 0), by nearly the same angle.
  const InteractionState x_right = testing::pulling_door_state(right_world);
  right_world.reset(x_right);
  left_world.reset(mirrored_in_door_frame(x_right, right.object));
  for (int i = 0; i < 150; ++i) {
    right_world.step(Vector6d::Zero(), kDt);
    left_world.step(Vector6d::Zero(), kDt);
    // How r_o moves as o_d grows: about -z_W through the hinge, towards the AM's side.
    const InteractionState& x = left_world.state();
    const Eigen::Vector3d expected = -Eigen::Vector3d::UnitZ().cross(x.object_point - hinge);
    EXPECT_TRUE(x.object_motion.isApprox(expected, 1e-12)) << "step " << i;
    EXPECT_GT(x.object_motion.normalized().dot(x.object_normal), 0.95) << "step " << i;
  }
  EXPECT_GT(right_world.state().object_angle, 0.3);
  EXPECT_GT(left_world.state().object_angle, 0.3);
  EXPECT_NEAR(left_world.state().object_angle, right_world.state().object_angle, 0.05);
  // Its panel turned about -z_W: the handle moved towards +y (the AM's side), the free edge
  // towards the hinge's x.
  EXPECT_GT(left_world.object().handle_top().y(), 0.1);
}

TEST(DoorWorld, HookRolledInBehindTheBarThenPulledOpensTheDoor) {
  // The insertion the paper describes, on a handle with its standoffs at the bar's ends (a hook
  // cannot drop in behind it from above): level, the hook beside the bar (2 cm to its hinge
  // side) and 10 cm out; in, behind the bar's depth (0.5 s); a 35 deg roll about the rod swings
  // the hook's lower end behind the bar (0.5 s); then a pull at 0.15 m/s. All through a_r alone.
  DoorWorldParams params;
  params.object.handle_leg_inset = 0.0;
  DoorWorld world(params);
  InteractionState x = testing::hooked_door_state(world, 0.0);
  x.body.position.y() += 0.10;
  x.reference.position = x.body.position;
  world.reset(x);
  const auto a_r = [](int i) {
    Vector6d a = Vector6d::Zero();
    const double t = i * kDt;
    if (t < 0.25) {
      a[1] = -1.6;  // bang-bang: 0.1 m along -y in 0.5 s
    } else if (t < 0.5) {
      a[1] = 1.6;
    } else if (t < 0.75) {
      a[3] = 9.77;  // about the rod: 9.77 rad/s^2 x 0.25 s^2 = 35 deg in 0.5 s
    } else if (t < 1.0) {
      a[3] = -9.77;
    } else if (t < 1.25) {
      a[1] = 0.6;  // then away from the door at 0.15 m/s
    }
    return a;
  };
  double roll_at_contact = 0.0;
  bool touched = false;
  for (int i = 0; i < 240; ++i) {
    world.step(a_r(i), kDt);
    const InteractionState& s = world.state();
    if (s.hook_contact && !touched) {
      touched = true;
      roll_at_contact = std::atan2(s.body.attitude(2, 1), s.body.attitude(2, 2));
    }
  }
  ASSERT_TRUE(touched);
  EXPECT_GT(roll_at_contact, 25.0 * std::numbers::pi / 180.0);
  EXPECT_GT(world.state().object_angle, 0.3);
  EXPECT_TRUE(world.state().hook_contact);
}

TEST(DoorWorld, HookDroppedInBehindTheBarsTopThenPulledOpensTheDoor) {
  // The default handle's standoffs sit 4.5 cm in from the bar's ends: level, the hook tip
  // 3.5 cm over the bar's top in the middle of the gap behind it, lowered 6 cm (0.5 s; the
  // upper standoff's top is 1.2 cm lower still), then pulled straight away from the closed door
  // at 0.15 m/s. All through a_r alone. A straight pull keeps the bar only for the first
  // 10 deg or so: the handle moves towards the hinge on its circle and leaves the hook.
  DoorWorld world;
  const DoorParams& d = world.params().object;
  const Eigen::Vector3d gap_top = d.hinge_position + d.gap_top_in_door_frame();  // closed door
  const Eigen::Vector3d tip = gap_top + Eigen::Vector3d(0.0, 0.0, 0.035 - d.gap_reach);
  world.reset(testing::level_with_tip_at(world, tip));
  EXPECT_FALSE(world.state().hook_contact);
  const auto a_r = [](int i) {
    Vector6d a = Vector6d::Zero();
    const double t = i * kDt;
    if (t < 0.25) {
      a[2] = -0.96;  // bang-bang: 6 cm down in 0.5 s
    } else if (t < 0.5) {
      a[2] = 0.96;
    } else if (t < 0.75) {
      a[1] = 0.6;  // then away from the door at 0.15 m/s
    }
    return a;
  };
  int contact_steps = 0;
  double lowest_tip = tip.z();
  for (int i = 0; i < 150; ++i) {
    world.step(a_r(i), kDt);
    const InteractionState& s = world.state();
    EXPECT_FALSE(s.unwanted_contact) << "step " << i;
    if (i * kDt < 0.5) {
      EXPECT_FALSE(s.hook_contact) << "step " << i;  // dropped in clear of everything
    }
    if (s.hook_contact) ++contact_steps;
    lowest_tip = std::min(lowest_tip, s.end_effector.z());
  }
  EXPECT_LT(lowest_tip, world.object().handle_top().z() - 0.02);
  EXPECT_GT(contact_steps, 60);
  EXPECT_GT(world.state().object_angle, 0.1);
}

TEST(DoorWorld, GapDistanceReferenceIsBehindTheBar) {
  DoorWorldParams params;
  params.object.distance_reference = DoorParams::DistanceReference::gap;
  DoorWorld gap(params);
  DoorWorld axis;  // bar_axis, the default
  const DoorParams& d = params.object;
  const Eigen::Vector3d top = d.hinge_position + d.handle_top_in_door_frame();
  const Eigen::Vector3d y = Eigen::Vector3d::UnitY();  // the closed door's normal
  // The hook tip 2 cm below the bar's top, 2 cm behind or 2 cm in front of the bar's axis.
  const auto distance = [](DoorWorld& world, const Eigen::Vector3d& tip) {
    world.reset(testing::level_with_tip_at(world, tip));
    return (world.state().end_effector - world.state().object_point).norm();
  };
  const Eigen::Vector3d behind = top - 0.02 * Eigen::Vector3d::UnitZ() - 0.02 * y;
  const Eigen::Vector3d in_front = top - 0.02 * Eigen::Vector3d::UnitZ() + 0.02 * y;
  EXPECT_NEAR(distance(axis, behind), 0.02, 1e-9);
  EXPECT_NEAR(distance(axis, in_front), 0.02, 1e-9);
  const double to_gap = 0.5 * (d.handle_standoff + d.handle_radius);
  EXPECT_NEAR(distance(gap, behind), to_gap - 0.02, 1e-9);
  EXPECT_NEAR(distance(gap, in_front), to_gap + 0.02, 1e-9);
  // The gap line runs from the top of the upper standoff to gap_reach over the bar's top.
  EXPECT_NEAR(distance(gap, top - to_gap * y + 0.1 * Eigen::Vector3d::UnitZ()),
              0.1 - d.gap_reach, 1e-9);
  EXPECT_NEAR(d.gap_bottom_in_door_frame().z(),
              d.upper_leg_height() + d.handle_leg_radius, 1e-12);
}

TEST(DoorWorld, StaticPushOnThePanelReportsTheAppliedForce) {
  DoorWorld world;
  const DoorParams& d = world.params().object;
  // Level, rod along -y_O, hook tip 5 mm in front of the panel at (0.15, 0.6) in O, and the
  // reference 20 cm into the door: the spring K_v,pos (r_r - r) pushes the door against its
  // closed stop, so nothing moves and the force on the door equals the spring's.
  InteractionState x = world.hover_state();
  const double hook_radius = world.params().geometry.rod_radius;
  const Eigen::Vector3d tip(0.15, 0.5 * d.thickness + hook_radius + 0.005, 0.6);
  x.body.position = d.hinge_position + tip - x.body.attitude * world.params().geometry.end_effector();
  x.reference.position = x.body.position - Eigen::Vector3d(0.0, 0.2, 0.0);
  world.reset(x);
  Eigen::Vector3d force = Eigen::Vector3d::Zero(), spring = Eigen::Vector3d::Zero();
  const double k = world.params().impedance.stiffness(0, 0);
  int n = 0;
  for (int i = 0; i < 300; ++i) {
    world.step(Vector6d::Zero(), kDt);
    const InteractionState& s = world.state();
    EXPECT_FALSE(s.unwanted_contact);
    if (i < 200) continue;  // settle for 3 s
    force += s.hook_force;
    spring += k * (s.reference.position - s.body.position);
    ++n;
  }
  force /= n;
  spring /= n;
  EXPECT_NEAR(world.state().object_angle, 0.0, 1e-3);
  EXPECT_NEAR(world.state().body.linear_velocity.norm(), 0.0, 1e-3);
  // Into the door (-y_O), about 3 N, within 1 % of the applied force.
  EXPECT_GT(-force.y(), 0.99 * force.norm());
  EXPECT_GT(force.norm(), 2.5);
  EXPECT_NEAR(force.norm(), spring.norm(), 0.01 * spring.norm());
  EXPECT_LT((force - spring).norm(), 0.01 * spring.norm());
}

/// The AM turned around (the rod pointing away from the door), its reference 0.3 m behind it:
/// it backs its platform into the panel.
InteractionState backing_into_the_panel(const DoorWorld& world) {
  InteractionState x = world.hover_state(0.3);
  x.body.attitude = bullet_detail::heading_rotation(std::numbers::pi / 2);  // x_B = +y_W
  x.body.position.y() = 0.3;
  x.reference.attitude = x.body.attitude;
  x.reference.position = x.body.position - Eigen::Vector3d(0.0, 0.3, 0.0);
  return x;
}

TEST(DoorWorld, PlatformTouchingTheDoorIsUnwantedContact) {
  DoorWorld world;
  // Turned around (the rod points away) and flying backwards into the panel.
  const InteractionState x = backing_into_the_panel(world);
  world.reset(x);
  bool unwanted = false, hook = false;
  for (int i = 0; i < 100; ++i) {
    world.step(Vector6d::Zero(), kDt);
    unwanted = unwanted || world.state().unwanted_contact;
    hook = hook || world.state().hook_contact;
  }
  EXPECT_TRUE(unwanted);
  EXPECT_FALSE(hook);
  EXPECT_TRUE(world.state().hook_force.isZero());
}

TEST(DoorWorld, ClearanceIsZeroAtATouchAndWithinTheHorizon) {
  DoorWorld world;
  const InteractionState x = backing_into_the_panel(world);
  world.reset(x);
  EXPECT_EQ(world.state().unwanted_clearance, InteractionState::kClearanceHorizon);
  double closest_before_touch = InteractionState::kClearanceHorizon;
  bool touched = false;
  for (int i = 0; i < 100 && !touched; ++i) {
    world.step(Vector6d::Zero(), kDt);
    const InteractionState& s = world.state();
    EXPECT_GE(s.unwanted_clearance, 0.0);
    EXPECT_LE(s.unwanted_clearance, InteractionState::kClearanceHorizon);
    if (s.unwanted_contact) {
      touched = true;
      EXPECT_EQ(s.unwanted_clearance, 0.0) << "step " << i;
    } else {
      closest_before_touch = std::min(closest_before_touch, s.unwanted_clearance);
    }
  }
  ASSERT_TRUE(touched);
  // Bullet keeps contact points from the touch on; before the first touch it reports no gap
  // here (a probe at 0.1 mm steps read the horizon down to the touch), so nothing is promised
  // about closest_before_touch but its range.
  EXPECT_GT(closest_before_touch, 0.0);
}

TEST(DoorWorld, PlacementMovesTheWholeScene) {
  DoorWorld world;
  DoorWorldParams p;
  p.object.hinge_position = Eigen::Vector3d(2.0, -1.0, 0.7);
  p.object.heading = 2.0;
  DoorWorld placed(p);
  world.reset(testing::pulling_door_state(world));
  placed.reset(testing::pulling_door_state(placed));
  for (int i = 0; i < 100; ++i) {
    world.step(Vector6d::Zero(), kDt);
    placed.step(Vector6d::Zero(), kDt);
  }
  EXPECT_GT(world.state().object_angle, 0.15);
  EXPECT_NEAR(placed.state().object_angle, world.state().object_angle, 1e-6);
  const Eigen::Matrix3d r = bullet_detail::heading_rotation(2.0);
  const Eigen::Vector3d offset = p.object.hinge_position - world.params().object.hinge_position;
  EXPECT_LT((placed.state().end_effector -
             (p.object.hinge_position + r * (world.state().end_effector -
                                             world.params().object.hinge_position)))
                .norm(),
            1e-6);
  EXPECT_LT((placed.state().object_normal - r * world.state().object_normal).norm(), 1e-6);
  EXPECT_GT(offset.norm(), 1.0);
}

TEST(DoorWorld, FeaturesDescribeTheHandleAndTheDoor) {
  DoorWorld world;
  const DoorParams& d = world.params().object;
  const InteractionState& x = world.state();
  // Closed door: normal +y_O, the handle's bar vertical at standoff + half the thickness.
  EXPECT_LT((x.object_normal - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  const auto& door = world.object();
  EXPECT_NEAR((door.handle_top() - door.handle_bottom()).norm(), d.handle_length, 1e-12);
  EXPECT_NEAR(door.handle_bottom().y(), d.hinge_position.y() + 0.5 * d.thickness + d.handle_standoff,
              1e-12);
  // hover_state: the hook 0.3 m in front of the bar's centre, the rod along -normal.
  EXPECT_NEAR((x.end_effector - x.object_point).norm(), 0.3, 1e-12);
  EXPECT_LT((x.rod_direction + x.object_normal).norm(), 1e-12);
  EXPECT_NEAR(x.floor_clearance,
              x.body.position.z() - 0.5 * world.params().geometry.body_height, 1e-12);
}

}  // namespace
}  // namespace amppi
