// The hook must not pass through the handle's bar or a valve spoke within a step. With the
// default 3.75 ms Bullet step, contact is found before the hook's axis crosses the bar's as long
// as it moves less than (hook radius + bar radius) = 17.5 mm per step: up to 4.67 m/s (spokes
// and rim have the bar's 1 cm collision radius). Here the hook is swept head-on at up to 4 m/s
// from many starting phases and never gets through (BulletSettings::physics_substeps = 2 would
// double the speed); with 15 ms steps it gets through, which shows the test would notice.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "scenes.hpp"

namespace amppi {
namespace {

constexpr double kDt = 0.015;

/// Sweeps the level hook along -y_W into the closed door's bar at `speed` (the reference moving
/// on at that speed), starting `start` in front of the bar's axis. Returns whether the hook's
/// tip ever got behind the bar's axis; `touched` says whether it met the bar.
bool sweep_into_bar(const DoorWorldParams& p, double speed, double start, bool& touched) {
  DoorWorld world(p);
  InteractionState x = world.hover_state(start);
  x.body.linear_velocity = Eigen::Vector3d(speed, 0.0, 0.0);  // x_B = -y_W: towards the door
  x.reference.linear_velocity = x.body.attitude * x.body.linear_velocity;
  world.reset(x);
  const double bar = world.object().handle_bottom().y();
  bool behind = false;
  touched = false;
  for (int i = 0; i < 12; ++i) {
    world.step(Vector6d::Zero(), kDt);
    behind = behind || world.state().end_effector.y() < bar;
    touched = touched || world.state().hook_contact;
  }
  return behind;
}

/// Sweeps the hook, inside the wheel at `angle` from spoke 0, along -y_W into spoke 0 (along
/// x_W) at `speed`; the valve's friction holds it still. Returns whether the hook's tip ever got
/// to the other side of the spoke's axis.
bool sweep_into_spoke(double speed, double angle, bool& touched) {
  ValveWorldParams p;
  p.object.friction = 100.0;
  ValveWorld world(p);
  InteractionState x = testing::hooked_valve_state(world, angle);
  const Eigen::Vector3d direction(0.0, -1.0, 0.0);
  x.body.linear_velocity = x.body.attitude.transpose() * direction * speed;
  x.reference.linear_velocity = direction * speed;
  world.reset(x);
  bool across = false;
  touched = false;
  for (int i = 0; i < 12; ++i) {
    world.step(Vector6d::Zero(), kDt);
    across = across || world.state().end_effector.y() < p.object.centre.y();
    touched = touched || world.state().hook_contact;
  }
  return across;
}

TEST(Tunnelling, HookSweptIntoTheHandleBarIsStopped) {
  const DoorWorldParams p;
  for (const double speed : {1.0, 2.0, 3.0, 4.0}) {
    for (int k = 0; k < 10; ++k) {
      const double start = 0.04 + 0.002 * k;  // phases across one step's travel
      bool touched = false;
      EXPECT_FALSE(sweep_into_bar(p, speed, start, touched))
          << "through the bar at " << speed << " m/s from " << start << " m";
      EXPECT_TRUE(touched);
    }
  }
}

TEST(Tunnelling, HookSweptIntoASpokeIsStopped) {
  for (const double speed : {1.0, 2.0, 3.0, 4.0}) {
    for (int k = 0; k < 10; ++k) {
      const double angle = (25.0 + 2.0 * k) * std::numbers::pi / 180.0;
      bool touched = false;
      EXPECT_FALSE(sweep_into_spoke(speed, angle, touched))
          << "through the spoke at " << speed << " m/s from " << angle << " rad";
      EXPECT_TRUE(touched);
    }
  }
}

TEST(Tunnelling, FifteenMillisecondStepsWouldLetTheHookThrough) {
  DoorWorldParams p;
  p.physics.controller_substeps = 1;
  int through = 0;
  for (int k = 0; k < 10; ++k) {
    bool touched = false;
    through += sweep_into_bar(p, 4.0, 0.04 + 0.002 * k, touched) ? 1 : 0;
  }
  EXPECT_GT(through, 0);
}

}  // namespace
}  // namespace amppi
