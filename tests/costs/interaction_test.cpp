// The interaction terms' options beyond eqs. (18)-(19) (include/amppi/costs/interaction.hpp):
// the absolute object error, the distance to a fixed point and the vertical term, as the valve
// task uses them; and that their defaults leave the paper's equations unchanged. Needs no
// Bullet: the terms only read InteractionState's fields.
#include "amppi/costs/interaction.hpp"

#include <gtest/gtest.h>

#include <cmath>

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

TEST(ValveCostDefaults, StayTableII) {
  // The valve example sets the options above; the library's ValveCost stays the paper's.
  const ValveCost valve;
  EXPECT_EQ(valve.term<ObjectCost>().shape, ObjectCost::Shape::quadratic);
  EXPECT_FALSE(valve.term<DistanceCost>().point.has_value());
  EXPECT_EQ(valve.term<DistanceCost>().vertical_weight, 0.0);
}

}  // namespace
}  // namespace amppi
