// The interaction costs (include/amppi/costs/interaction.hpp): each term against its equation,
// Table II's defaults in DoorCost and ValveCost, each term reported on its own, and the costs on
// real door and valve rollouts.
#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "amppi/core/concepts.hpp"
#include "amppi/costs/interaction.hpp"
#include "scenes.hpp"

namespace amppi {
namespace {

static_assert(CostFor<DoorCost, DoorWorld>, "DoorCost must be a Cost for DoorWorld");
static_assert(CostFor<ValveCost, ValveWorld>, "ValveCost must be a Cost for ValveWorld");
static_assert(detail::check_cost<DoorCost, DoorWorld>());

InteractionState state() {
  InteractionState x;
  x.end_effector = Eigen::Vector3d(1.0, 2.0, 3.0);
  x.object_point = x.end_effector;
  x.object_normal = Eigen::Vector3d::UnitY();
  x.rod_direction = -Eigen::Vector3d::UnitY();
  x.floor_clearance = 1.0;
  return x;
}

TEST(InteractionCosts, ObjectIsEquation18) {
  const ObjectCost c{.reference = 1.5, .weight = 150.0};
  InteractionState x = state();
  x.object_angle = 1.0;
  EXPECT_DOUBLE_EQ(c(x), 150.0 * 0.25);
  x.object_angle = 1.5;
  EXPECT_EQ(c(x), 0.0);
}

TEST(InteractionCosts, DistanceIsEquation19) {
  const DistanceCost c{.weight = 100.0, .threshold = 0.03};
  InteractionState x = state();
  x.end_effector.x() += 0.029;
  EXPECT_EQ(c(x), 0.0);
  x.end_effector.x() += 0.021;  // d = 0.05
  EXPECT_NEAR(c(x), 100.0 * 0.02, 1e-12);
}

TEST(InteractionCosts, ForceIsEquation20) {
  const ForceCost c{.weight = 2.0};
  InteractionState x = state();
  x.hook_force = Eigen::Vector3d(3.0, 0.0, 4.0);
  EXPECT_DOUBLE_EQ(c(x), 2.0 * 25.0);
}

TEST(InteractionCosts, OrthogonalityIsEquation21) {
  const OrthogonalityCost c{.weight = 100.0};
  InteractionState x = state();
  EXPECT_NEAR(c(x), 0.0, 1e-12);  // rod straight into the door: gamma = 0
  const double g = 0.3;
  x.rod_direction = Eigen::Vector3d(std::sin(g), -std::cos(g), 0.0);
  EXPECT_NEAR(c(x), 100.0 * (1.0 - std::cos(g)), 1e-12);
  x.rod_direction = Eigen::Vector3d::UnitX();  // along the door: gamma = pi / 2
  EXPECT_NEAR(c(x), 100.0, 1e-12);
  x.rod_direction = Eigen::Vector3d::UnitY();  // pointing away: counted as pi / 2
  EXPECT_NEAR(c(x), 100.0, 1e-12);
}

TEST(InteractionCosts, PullChargesForThePushNotAppliedTowardsTheReference) {
  InteractionState x = state();
  x.object_angle = 0.0;
  x.object_motion = Eigen::Vector3d(0.0, 0.3, 0.0);  // r_o moves along +y as o grows
  PullCost pull{.weight = 10.0, .reference = 1.0, .band = 0.1, .max_force = 8.0,
                .rate_scale = std::numeric_limits<double>::infinity()};
  x.hook_force.setZero();
  EXPECT_DOUBLE_EQ(pull(x), 80.0);  // nothing pushed: Q_p F_max
  x.hook_force = Eigen::Vector3d(2.0, 3.0, 0.0);
  EXPECT_DOUBLE_EQ(pull(x), 50.0);  // 3 N along the motion
  x.hook_force = Eigen::Vector3d(0.0, 12.0, 0.0);
  EXPECT_DOUBLE_EQ(pull(x), 0.0);   // beyond F_max, nothing more
  x.hook_force = Eigen::Vector3d(0.0, -3.0, 0.0);
  EXPECT_DOUBLE_EQ(pull(x), 80.0);  // pushing the wrong way earns nothing
  // Past o*, the push that turns it back counts; within the band the charge fades.
  x.object_angle = 1.5;
  EXPECT_DOUBLE_EQ(pull(x), 50.0);
  x.object_angle = 0.95;
  x.hook_force.setZero();
  EXPECT_NEAR(pull(x), 0.5 * 80.0, 1e-9);
  x.object_angle = 1.0;
  EXPECT_DOUBLE_EQ(pull(x), 0.0);
  // It lets go as the hook turns the object towards o*: half at half of rate_scale, none
  // beyond it; turning away, it charges in full; turned by anything but the hook, in full.
  x.object_angle = 0.0;
  x.object_rate = 0.15;
  x.hook_contact = false;
  PullCost by_the_rod = pull;
  by_the_rod.rate_scale = 0.3;
  EXPECT_DOUBLE_EQ(by_the_rod(x), 80.0);
  x.hook_contact = true;
  PullCost moving = pull;
  moving.rate_scale = 0.3;
  EXPECT_NEAR(moving(x), 0.5 * 80.0, 1e-9);
  x.object_rate = 0.6;
  EXPECT_DOUBLE_EQ(moving(x), 0.0);
  x.object_rate = -0.6;
  EXPECT_DOUBLE_EQ(moving(x), 80.0);
  x.object_rate = 0.0;
  // Off by default: the paper's cost.
  EXPECT_DOUBLE_EQ(PullCost{}(x), 0.0);
  EXPECT_DOUBLE_EQ(DoorCost{}.term<PullCost>().weight, 0.0);
  EXPECT_DOUBLE_EQ(ValveCost{}.term<PullCost>().weight, 0.0);
}

TEST(InteractionCosts, FloorAndUnwantedContact) {
  const FloorCost floor{.weight = 100.0, .threshold = 0.1};
  const UnwantedContactCost contact{.weight = 10.0};
  InteractionState x = state();
  EXPECT_EQ(floor(x), 0.0);
  x.floor_clearance = 0.05;
  EXPECT_NEAR(floor(x), 50.0, 1e-12);
  x.floor_clearance = -0.1;
  EXPECT_NEAR(floor(x), 200.0, 1e-12);
  EXPECT_EQ(contact(x), 0.0);
  x.unwanted_contact = true;
  EXPECT_EQ(contact(x), 10.0);
}

TEST(InteractionCosts, UnwantedContactMarginChargesNearMissesLinearly) {
  InteractionState x = state();
  EXPECT_EQ(x.unwanted_clearance, InteractionState::kClearanceHorizon);  // nothing near
  const UnwantedContactCost touch_only{.weight = 100.0};
  const UnwantedContactCost with_margin{.weight = 100.0, .margin = 0.005};
  x.unwanted_clearance = 0.001;
  EXPECT_EQ(touch_only(x), 0.0);  // the default: a near miss is free, as before
  EXPECT_NEAR(with_margin(x), 80.0, 1e-9);
  x.unwanted_clearance = 0.005;
  EXPECT_EQ(with_margin(x), 0.0);  // at the margin and beyond: nothing
  x.unwanted_clearance = 0.0;
  EXPECT_EQ(with_margin(x), 100.0);
  x.unwanted_clearance = 0.01;
  x.unwanted_contact = true;  // a touch costs the full weight whatever the gap reads
  EXPECT_EQ(with_margin(x), 100.0);
  EXPECT_EQ(touch_only(x), 100.0);
  EXPECT_EQ(DoorCost{}.term<UnwantedContactCost>().margin, 0.0);
}

TEST(InteractionCosts, DefaultsAreTableII) {
  const DoorCost door;
  EXPECT_EQ(door.term<PoseCost>().position_weight, 0.0);
  EXPECT_EQ(door.term<PoseCost>().attitude_weight, 0.0);
  EXPECT_EQ(door.term<ObjectCost>().weight, 150.0);
  EXPECT_EQ(door.term<ObjectCost>().reference, std::numbers::pi / 2);
  EXPECT_EQ(door.term<DistanceCost>().weight, 100.0);
  EXPECT_EQ(door.term<DistanceCost>().threshold, 0.03);
  EXPECT_EQ(door.term<ForceCost>().weight, 1.0);
  EXPECT_EQ(door.term<OrthogonalityCost>().weight, 100.0);
  const ValveCost valve;
  EXPECT_EQ(valve.term<PoseCost>().position_weight, 0.0);
  EXPECT_EQ(valve.term<PoseCost>().attitude_weight, 10.0);
  EXPECT_EQ(valve.term<ObjectCost>().weight, 1.0);
  EXPECT_EQ(valve.term<DistanceCost>().threshold, 0.08);
  EXPECT_EQ(valve.term<ForceCost>().weight, 1.0);
  EXPECT_EQ(DoorCost::names[4], "orthogonality");
  EXPECT_EQ(DoorCost::index("contact"), 6u);
  EXPECT_EQ(ValveCost::index("contact"), 5u);
  // Terms beyond the paper's are off or mild by default.
  EXPECT_EQ(door.term<TiltCost>().weight, 0.0);
  EXPECT_EQ(valve.term<TiltCost>().weight, 0.0);
}

TEST(InteractionCosts, TheEnvelopeChargesTheReferenceOutsideIt) {
  ReferenceEnvelopeCost envelope{.weight = 1000.0, .max_distance = 0.5, .min_height = 0.3};
  InteractionState x;
  x.body.position = Eigen::Vector3d(0.0, 0.0, 1.0);
  x.reference.position = Eigen::Vector3d(0.4, 0.0, 1.0);
  EXPECT_EQ(envelope(x), 0.0);  // inside
  x.reference.position = Eigen::Vector3d(0.7, 0.0, 1.0);
  EXPECT_NEAR(envelope(x), 1000.0 * 0.2, 1e-9);  // 0.2 m beyond the distance
  x.body.position = Eigen::Vector3d(0.0, 0.0, 0.2);
  x.reference.position = Eigen::Vector3d(0.0, 0.0, 0.1);
  EXPECT_NEAR(envelope(x), 1000.0 * 0.2, 1e-9);  // 0.2 m below the lowest height
  x.reference.position = Eigen::Vector3d(0.0, 0.0, -4.0);  // far below the floor: both
  EXPECT_NEAR(envelope(x), 1000.0 * ((4.2 - 0.5) + 4.3), 1e-9);
  EXPECT_EQ(ReferenceEnvelopeCost{}(x), 0.0);  // unbounded by default: the paper's cost
  EXPECT_EQ(DoorCost::names.back(), "envelope");
  EXPECT_EQ(ValveCost::names.back(), "envelope");
}

TEST(InteractionCosts, EachTermIsReportedOnItsOwnAndTheySumToTheStageCost) {
  DoorWorld world;
  DoorCost cost;
  world.reset(testing::pulling_door_state(world));
  for (int i = 0; i < 60; ++i) world.step(Vector6d::Zero(), 0.015);
  const InteractionState& x = world.state();
  ASSERT_TRUE(x.hook_contact);
  const auto parts = cost.stage_terms(x, Vector6d::Zero(), 0.0);
  double sum = 0.0;
  for (double p : parts) sum += p;
  EXPECT_NEAR(cost.stage(x, Vector6d::Zero(), 0.0), sum, 1e-12 * std::abs(sum));
  EXPECT_EQ(parts[0], 0.0);                                              // pose: off
  EXPECT_NEAR(parts[1], 150.0 * std::pow(x.object_angle - std::numbers::pi / 2, 2), 1e-9);
  EXPECT_EQ(parts[2], 0.0);                                              // hooked: d < 3 cm
  EXPECT_NEAR(parts[3], x.hook_force.squaredNorm(), 1e-12);
  EXPECT_GT(parts[3], 0.0);                                              // pulling
  EXPECT_LT(parts[4], 100.0 * (1.0 - std::cos(0.3)));                  // about square on
  EXPECT_EQ(parts[5], 0.0);                                              // far above the floor
  // Opening lowers the object cost: the rollout's cost falls as the door opens.
  const double at_start = cost.term<ObjectCost>()(testing::pulling_door_state(world));
  EXPECT_LT(parts[1], at_start);
}

TEST(InteractionCosts, ValveCostOnAValveRollout) {
  ValveWorld world;
  ValveCost cost;
  cost.term<ObjectCost>().reference = 1.0;
  cost.term<PoseCost>().goal_attitude = world.hover_state().body.attitude;
  world.reset(testing::pushing_valve_state(world));
  for (int i = 0; i < 60; ++i) world.step(Vector6d::Zero(), 0.015);
  const InteractionState& x = world.state();
  const auto parts = cost.stage_terms(x, Vector6d::Zero(), 0.0);
  EXPECT_EQ(parts[2], 0.0);  // the hook inside the wheel is within 8 cm of the rim
  EXPECT_GT(parts[0], 0.0);  // the push tilts the AM a little: Q_att acts
  EXPECT_LT(parts[0], 1.0);
  EXPECT_NEAR(parts[1], std::pow(x.object_angle - 1.0, 2), 1e-12);
  EXPECT_TRUE(std::isfinite(cost.terminal(x)));
}

}  // namespace
}  // namespace amppi
