// The interaction terms' options beyond eqs. (18)-(19) (include/amppi/costs/interaction.hpp):
// the absolute object error, the distance to a fixed point or to a wheel's spokes and the
// vertical term, as the valve task uses them; and that their defaults leave the paper's
// equations unchanged. Needs no Bullet: the terms only read InteractionState's fields.
#include "amppi/costs/interaction.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace amppi {
namespace {

InteractionState hook_at(const Eigen::Vector3d& tip, const Eigen::Vector3d& object_point) {
  InteractionState x;
  x.end_effector = tip;
  x.object_point = object_point;
  return x;
}

TEST(ObjectCostShape, QuadraticByDefaultAbsoluteWhenAsked) {
  ObjectCost c{.reference = 6.0, .weight = 30.0};
  EXPECT_EQ(c.shape, ObjectCost::Shape::quadratic);
  InteractionState x;
  x.object_angle = 5.8;
  EXPECT_NEAR(c(x), 30.0 * 0.04, 1e-12);  // eq. (18)
  c.shape = ObjectCost::Shape::absolute;
  EXPECT_NEAR(c(x), 30.0 * 0.2, 1e-12);
  x.object_angle = 6.3;  // beyond the reference: the same pull back
  EXPECT_NEAR(c(x), 30.0 * 0.3, 1e-12);
  x.object_angle = 6.0;
  EXPECT_EQ(c(x), 0.0);
}

TEST(ObjectCostShape, AbsolutePullsAsHardNearTheReferenceAsFarFromIt) {
  // What one step of 0.1 rad towards o* gains, 0.2 rad and 6 rad short of it: the quadratic's
  // gain shrinks with the error, the absolute one's does not.
  const auto gain = [](const ObjectCost& c, double error) {
    InteractionState a, b;
    a.object_angle = c.reference - error;
    b.object_angle = c.reference - (error - 0.1);
    return c(a) - c(b);
  };
  ObjectCost quadratic{.reference = 6.0, .weight = 30.0};
  ObjectCost absolute = quadratic;
  absolute.shape = ObjectCost::Shape::absolute;
  EXPECT_GT(gain(quadratic, 6.0), 10.0 * gain(quadratic, 0.2));
  EXPECT_NEAR(gain(absolute, 6.0), gain(absolute, 0.2), 1e-9);
}

TEST(DistanceCostPoint, DefaultsAreEquation19OnTheObjectPoint) {
  const DistanceCost c{.weight = 100.0, .threshold = 0.08};
  EXPECT_FALSE(c.point.has_value());
  EXPECT_EQ(c.vertical_weight, 0.0);
  const Eigen::Vector3d rim(0.11, 0.0, 1.0);
  EXPECT_EQ(c(hook_at(rim + Eigen::Vector3d(0.05, 0.0, 0.05), rim)), 0.0);  // d = 7 cm
  EXPECT_NEAR(c(hook_at(rim + Eigen::Vector3d(0.1, 0.0, 0.0), rim)), 100.0 * 0.02, 1e-12);
}

TEST(DistanceCostPoint, AFixedPointReplacesTheObjectPoint) {
  // The valve's case: measured from the hub, d_min = 8 cm is a ball inside the 11 cm rim, so a
  // hook hovering just outside the rim (within 8 cm of the rim's centre line) is drawn back in.
  const Eigen::Vector3d hub(0.0, 0.0, 1.0);
  const Eigen::Vector3d rim(0.11, 0.0, 1.0);
  DistanceCost c{.weight = 100.0, .threshold = 0.08};
  const InteractionState outside = hook_at(hub + Eigen::Vector3d(0.14, 0.0, 0.02), rim);
  EXPECT_EQ(c(outside), 0.0);
  c.point = hub;
  EXPECT_NEAR(c(outside), 100.0 * (std::hypot(0.14, 0.02) - 0.08), 1e-12);
  EXPECT_EQ(c(hook_at(hub + Eigen::Vector3d(0.06, 0.0, 0.0), rim)), 0.0);  // between the spokes
}

TEST(DistanceCostPoint, TheVerticalTermHoldsTheHookAtTheHeightOfThePoint) {
  const Eigen::Vector3d target(0.0, 0.0, 0.99);  // 1 cm below a valve plane at z = 1 m
  DistanceCost c{.weight = 100.0, .threshold = 0.08, .point = target, .vertical_weight = 2000.0};
  // Inside the ball, where eq. (19) is zero: the hook over the hub costs, the hook in the
  // valve plane between the spokes does not.
  const InteractionState over_hub = hook_at(target + Eigen::Vector3d(0.01, 0.0, 0.05), target);
  EXPECT_NEAR(c(over_hub), 2000.0 * 0.0025, 1e-12);
  EXPECT_EQ(c(hook_at(target + Eigen::Vector3d(0.06, 0.0, 0.0), target)), 0.0);
  // Outside it both add up.
  const Eigen::Vector3d far = target + Eigen::Vector3d(0.1, 0.0, 0.03);
  EXPECT_NEAR(c(hook_at(far, target)), 100.0 * (std::hypot(0.1, 0.03) - 0.08) + 2000.0 * 0.0009,
              1e-12);
}

/// A three-spoke wheel at (1, 2, 1) with x_V at 90 deg from x_W.
DistanceCost::Spokes wheel(int direction) {
  return {.centre = Eigen::Vector3d(1.0, 2.0, 1.0),
          .heading = std::numbers::pi / 2,
          .count = 3,
          .inner_radius = 0.03,
          .outer_radius = 0.09,
          .offset = 0.02,
          .height = -0.01,
          .clear_height = 0.03,
          .direction = direction};
}

/// The hook over the wheel at `angle` from x_V and `radius` from the axis, at `z` over the hub.
Eigen::Vector3d over_wheel(double angle, double radius, double z) {
  const double a = std::numbers::pi / 2 + angle;  // heading + angle, in F_W
  return {1.0 + radius * std::cos(a), 2.0 + radius * std::sin(a), 1.0 + z};
}

TEST(DistanceCostSpokes, TheTargetIsTheFaceOfTheNextSpokeInTheTurningDirection) {
  constexpr double pi = std::numbers::pi;
  const double valve = 0.3;  // spokes at 0.3, 0.3 + 2 pi/3, 0.3 + 4 pi/3 from x_V
  // Turning up: the hook at 1.0 rad pushes the spoke at 0.3 + 2 pi/3 = 2.39 rad, from behind
  // it (offset against the turning direction), at the hook's radius and at `height`.
  const Eigen::Vector3d hook = over_wheel(1.0, 0.05, 0.04);
  const double spoke = 0.3 + 2 * pi / 3;
  const Eigen::Vector3d up = wheel(1).target(hook, valve);
  const Eigen::Vector3d along(std::cos(pi / 2 + spoke), std::sin(pi / 2 + spoke), 0.0);
  const Eigen::Vector3d across(-along.y(), along.x(), 0.0);
  EXPECT_TRUE(up.isApprox(Eigen::Vector3d(1, 2, 0.99) + 0.05 * along - 0.02 * across, 1e-12))
      << up.transpose();
  // Turning down: the spoke behind the hook, at 0.3 rad, from its other side.
  const Eigen::Vector3d down = wheel(-1).target(hook, valve);
  const Eigen::Vector3d along0(std::cos(pi / 2 + 0.3), std::sin(pi / 2 + 0.3), 0.0);
  const Eigen::Vector3d across0(-along0.y(), along0.x(), 0.0);
  EXPECT_TRUE(down.isApprox(Eigen::Vector3d(1, 2, 0.99) + 0.05 * along0 + 0.02 * across0, 1e-12))
      << down.transpose();
  // The same for any number of whole turns of the wheel.
  EXPECT_TRUE(wheel(1).target(hook, valve + 4 * pi).isApprox(up, 1e-12));
  // A hook just past a spoke (it slipped over) is sent on to the next one.
  const Eigen::Vector3d past = over_wheel(spoke + 0.01, 0.05, 0.0);
  const Eigen::Vector3d next = wheel(1).target(past, valve);
  const double next_angle = std::atan2(next.y() - 2.0, next.x() - 1.0) - pi / 2;
  EXPECT_GT(std::remainder(next_angle - spoke, 2 * pi), 1.5) << "stays on the spoke it passed";
}

TEST(DistanceCostSpokes, AHookBesideTheWheelIsDrawnOverTheRimFirst) {
  // Beyond outer_radius r_o is at clear_height, at outer_radius; inside, it drops to height.
  const Eigen::Vector3d outside = over_wheel(1.0, 0.14, -0.01);
  const Eigen::Vector3d target = wheel(1).target(outside, 0.0);
  EXPECT_NEAR(target.z(), 1.03, 1e-12);
  EXPECT_NEAR(std::hypot(target.x() - 1.0, target.y() - 2.0), std::hypot(0.09, 0.02), 1e-12);
  EXPECT_NEAR(wheel(1).target(over_wheel(1.0, 0.08, 0.05), 0.0).z(), 0.99, 1e-12);
  // Inside the hub's clearance the radius is held at inner_radius.
  const Eigen::Vector3d near_axis = wheel(1).target(over_wheel(1.0, 0.001, 0.0), 0.0);
  EXPECT_NEAR(std::hypot(near_axis.x() - 1.0, near_axis.y() - 2.0), std::hypot(0.03, 0.02), 1e-12);
}

TEST(DistanceCostSpokes, TakePrecedenceOverTheFixedPointAndAddTheVerticalTerm) {
  const Eigen::Vector3d hook = over_wheel(1.0, 0.05, 0.04);
  DistanceCost c{.weight = 100.0,
                 .threshold = 0.015,
                 .point = Eigen::Vector3d(5, 5, 5),
                 .spokes = wheel(1),
                 .vertical_weight = 2000.0};
  const Eigen::Vector3d r = hook - wheel(1).target(hook, 0.3);
  InteractionState x = hook_at(hook, Eigen::Vector3d(9, 9, 9));
  x.object_angle = 0.3;
  EXPECT_NEAR(c(x), 100.0 * (r.norm() - 0.015) + 2000.0 * r.z() * r.z(), 1e-12);
  EXPECT_TRUE(std::isnan(c(hook_at(Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d::Zero()))));
}

TEST(DistanceCostSpokes, InvalidFieldsThrowNamingThem) {
  EXPECT_NO_THROW(wheel(1).validate());
  EXPECT_NO_THROW(wheel(-1).validate());
  const auto expect_throws = [](DistanceCost::Spokes s, const std::string& field) {
    try {
      s.validate();
      ADD_FAILURE() << field << ": no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  auto s = wheel(1);
  s.count = 0;
  expect_throws(s, "count");
  s = wheel(1);
  s.inner_radius = -0.01;
  expect_throws(s, "inner_radius");
  s = wheel(1);
  s.outer_radius = 0.02;  // below inner_radius
  expect_throws(s, "outer_radius");
  s = wheel(1);
  s.offset = -1.0;
  expect_throws(s, "offset");
  s = wheel(1);
  s.direction = 0;
  expect_throws(s, "direction");
  s = wheel(1);
  s.centre.x() = NAN;
  expect_throws(s, "centre");
  s = wheel(1);
  s.clear_height = INFINITY;
  expect_throws(s, "clear_height");
}

TEST(ValveCostDefaults, StayTableII) {
  // The valve example sets the options above; the library's ValveCost stays the paper's.
  const ValveCost valve;
  EXPECT_EQ(valve.term<ObjectCost>().shape, ObjectCost::Shape::quadratic);
  EXPECT_FALSE(valve.term<DistanceCost>().point.has_value());
  EXPECT_EQ(valve.term<DistanceCost>().vertical_weight, 0.0);
}

}  // namespace
}  // namespace amppi
