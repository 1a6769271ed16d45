// The valve world: free, unlimited rotation in both directions, friction and damping, the hook
// turning it both ways by pushing a spoke, and the rim feature of eq. (19).
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "amppi/bullet/valve.hpp"
#include "scenes.hpp"

namespace amppi {
namespace {

constexpr double kDt = 0.015;

InteractionState valve_alone(const ValveWorld& w, double angle, double rate) {
  InteractionState x = w.hover_state(1.0);
  x.object_angle = angle;
  x.object_rate = rate;
  return x;
}

TEST(ValveWorld, TurnsFreelyAndWithoutLimitInBothDirections) {
  ValveWorldParams p;
  p.object.friction = 0.0;
  p.object.damping = 0.0;
  ValveWorld world(p);
  for (const double rate : {12.0, -12.0}) {
    world.reset(valve_alone(world, 0.5, rate));
    for (int i = 0; i < 100; ++i) world.step(Vector6d::Zero(), kDt);
    // 1.5 s at 12 rad/s: almost three turns, counted, not wrapped.
    EXPECT_NEAR(world.state().object_angle, 0.5 + rate * 1.5, 1e-9);
    EXPECT_EQ(world.state().object_rate, rate);
  }
}

TEST(ValveWorld, FrictionStopsItSymmetrically) {
  ValveWorld world;  // friction 0.2 N m, damping 0.05 N m s / rad
  const double inertia = world.params().object.mass * std::pow(world.params().object.rim_radius, 2);
  const double c = world.params().object.damping, f = world.params().object.friction;
  world.reset(valve_alone(world, 0.0, 3.0));
  // The model's discretisation of I dw/dt = -f - c w: w+ = w - h (f + c w) / I, stopping at
  // 0, then angle += h w+ (semi-implicit Euler at h = 3.75 ms).
  double rate = 3.0, discrete = 0.0;
  const double h = kDt / world.params().physics.controller_substeps;
  for (int i = 0; i < 200; ++i) {
    world.step(Vector6d::Zero(), kDt);
    for (int k = 0; k < world.params().physics.controller_substeps; ++k) {
      rate = std::max(0.0, rate - h * (f + c * rate) / inertia);
      discrete += h * rate;
    }
  }
  const double forward = world.state().object_angle;
  EXPECT_NEAR(forward, discrete, 1e-9);
  EXPECT_NEAR(world.state().object_rate, 0.0, 1e-12) << "Coulomb friction holds it at rest";
  world.reset(valve_alone(world, 0.0, -3.0));
  for (int i = 0; i < 200; ++i) world.step(Vector6d::Zero(), kDt);
  EXPECT_NEAR(world.state().object_angle, -forward, 1e-12);
  // In continuous time it stops after (I / c) ln(1 + c w0 / f) = 0.068 s, having turned
  // (I / c) (w0 - f / c ln(1 + c w0 / f)) = 0.092 rad; the 3.75 ms steps lose about h w0 / 2.
  const double turned = inertia / c * (3.0 - f / c * std::log(1.0 + c * 3.0 / f));
  EXPECT_NEAR(forward, turned, h * 3.0);
}

TEST(ValveWorld, SpokeCountAndRimRadiusShapeTheWheel) {
  for (int spokes = 3; spokes <= 6; ++spokes) {
    ValveWorldParams p;
    p.object.spokes = spokes;
    p.object.rim_radius = 0.15;
    ValveWorld world(p);
    const auto* shape =
        static_cast<const btCompoundShape*>(world.object().body().getCollisionShape());
    EXPECT_EQ(shape->getNumChildShapes(), 1 + spokes + p.object.rim_segments);
    // Spoke i lies along heading + 2 pi i / n.
    for (int i = 1; i <= spokes; ++i) {
      const btVector3 c = shape->getChildTransform(i).getOrigin();
      const double a = 2.0 * std::numbers::pi * (i - 1) / spokes;
      EXPECT_NEAR(std::atan2(c.y(), c.x()), std::remainder(a, 2.0 * std::numbers::pi), 1e-12);
    }
  }
  ValveParams bad;
  for (int spokes : {0, 2, 7}) {
    bad.spokes = spokes;
    EXPECT_THROW(bad.validate(), std::invalid_argument) << spokes;
  }
}

TEST(ValveWorld, HookPushingASpokeTurnsItBothWays) {
  ValveWorld world;
  const Eigen::Vector3d centre = world.params().object.centre;
  for (const double direction : {1.0, -1.0}) {
    // Positive: 12 deg short of spoke 1 (at 120 deg), moving towards it; negative: the mirror,
    // 12 deg past spoke 0, moving back towards it.
    const double angle = direction > 0 ? 108.0 * std::numbers::pi / 180.0
                                       : 12.0 * std::numbers::pi / 180.0;
    InteractionState x = testing::hooked_valve_state(world, angle);
    x.reference.linear_velocity =
        direction * 0.3 * Eigen::Vector3d(-std::sin(angle), std::cos(angle), 0.0);
    world.reset(x);
    int contact_steps = 0;
    double angular_impulse = 0.0;
    for (int i = 0; i < 100; ++i) {
      world.step(Vector6d::Zero(), kDt);
      const InteractionState& s = world.state();
      if (!s.hook_contact) continue;
      ++contact_steps;
      // The force's moment about the axis turns the valve the way it goes. (Late in the run the
      // hook, moving on a straight line, also meets the rim, whose push is radial: no moment.)
      const double moment = (s.end_effector - centre).cross(s.hook_force).z();
      angular_impulse += moment * kDt;
      if (std::abs(moment) > 0.05) {
        EXPECT_GT(direction * moment, 0.0) << "step " << i;
      }
    }
    EXPECT_GT(contact_steps, 80);
    EXPECT_GT(direction * angular_impulse, 0.2);  // N m s
    EXPECT_GT(direction * world.state().object_angle, 0.2);
  }
}

TEST(ValveWorld, DistanceFeatureIsTheClosestPointOfTheRim) {
  ValveWorldParams p;
  p.object.centre = Eigen::Vector3d(1.0, 2.0, 1.2);
  p.object.heading = 0.7;
  ValveWorld world(p);
  const InteractionState x0 = testing::hooked_valve_state(world);
  world.reset(x0);
  const InteractionState& x = world.state();
  const Eigen::Vector3d radial = x.object_point - p.object.centre;
  EXPECT_NEAR(radial.norm(), p.object.rim_radius, 1e-12);
  EXPECT_NEAR(radial.z(), 0.0, 1e-12);
  // The hook hangs 7.5 cm from the axis, 1 cm below the plane: 3.5 cm in, 1 cm down.
  EXPECT_NEAR((x.end_effector - x.object_point).norm(), std::hypot(0.035, 0.01), 1e-9);
  EXPECT_LT((x.object_normal - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  // hover_state puts the hook `distance` outside the rim's surface, 5 cm above the plane.
  world.reset(world.hover_state(0.3));
  const InteractionState& h = world.state();
  EXPECT_NEAR((h.end_effector - p.object.centre).head<2>().norm(),
              p.object.rim_radius + p.object.rim_section_radius + 0.3, 1e-12);
}

}  // namespace
}  // namespace amppi
