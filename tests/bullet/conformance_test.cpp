// One Model conformance suite, run over both Bullet worlds: the Model concept, exact reset
// (a rollout is bit-identical after thirty others, and in a freshly built world), exact
// snapshots (SnapshotModel), independent copies, copy assignment, and finite outputs.
#include <vector>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "amppi/core/concepts.hpp"
#include "scenes.hpp"

namespace amppi {
namespace {

static_assert(Model<DoorWorld>, "DoorWorld must be an amppi::Model");
static_assert(Model<ValveWorld>, "ValveWorld must be an amppi::Model");
static_assert(detail::check_model<DoorWorld>() && detail::check_model<ValveWorld>());
static_assert(SnapshotModel<DoorWorld> && SnapshotModel<ValveWorld>);

constexpr double kDt = 0.015;
constexpr int kSteps = 66;

/// Starts in which the hook is about to pull the handle or push a spoke.
InteractionState engaged(const DoorWorld& w) { return testing::pulling_door_state(w); }
InteractionState engaged(const ValveWorld& w) { return testing::pushing_valve_state(w); }

template <class World>
std::vector<InteractionState> roll_out(World& world, const InteractionState& x0,
                                       const std::vector<Vector6d>& u) {
  world.reset(x0);
  std::vector<InteractionState> states;
  states.reserve(u.size());
  for (const Vector6d& a : u) {
    world.step(a, kDt);
    states.push_back(world.state());
  }
  return states;
}

void expect_identical(const std::vector<InteractionState>& a,
                      const std::vector<InteractionState>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_TRUE(testing::identical(a[i], b[i])) << "first difference at step " << i;
  }
}

template <class World>
class WorldConformance : public ::testing::Test {};
using Worlds = ::testing::Types<DoorWorld, ValveWorld>;
TYPED_TEST_SUITE(WorldConformance, Worlds);

TYPED_TEST(WorldConformance, RolloutAfterThirtyOthersIsBitIdenticalAndMatchesAFreshWorld) {
  TypeParam world;
  const InteractionState x0 = engaged(world);
  const std::vector<Vector6d> u_a = testing::random_inputs(1, kSteps);
  const auto first = roll_out(world, x0, u_a);
  // Rollout A is in contact for part of the horizon, or the test would prove little.
  int contact_steps = 0;
  for (const auto& x : first) contact_steps += x.hook_contact ? 1 : 0;
  EXPECT_GT(contact_steps, 5);

  int others_in_contact = 0;
  for (unsigned k = 0; k < 30; ++k) {
    // Other starts and inputs, some of them pushing hard, so that contacts of all kinds were
    // cached before A runs again.
    InteractionState x = x0;
    x.body.position.x() += 0.01 * (static_cast<double>(k % 5) - 2.0);
    x.object_angle = 0.05 * (k % 3);
    const auto states = roll_out(world, x, testing::random_inputs(100 + k, kSteps, 2.0));
    for (const auto& s : states) {
      if (s.hook_contact || s.unwanted_contact) {
        ++others_in_contact;
        break;
      }
    }
  }
  EXPECT_GT(others_in_contact, 10);

  const auto again = roll_out(world, x0, u_a);
  expect_identical(first, again);

  TypeParam fresh;
  const auto in_fresh = roll_out(fresh, x0, u_a);
  expect_identical(first, in_fresh);
}

TYPED_TEST(WorldConformance, RestoreResumesARolloutInContactToTheBit) {
  TypeParam world;
  const InteractionState x0 = engaged(world);
  const std::vector<Vector6d> u = testing::random_inputs(1, kSteps);
  const auto straight = roll_out(world, x0, u);
  // Saved at several points of the horizon, in contact or not, each resumed after other
  // rollouts have filled the contact caches with points of their own.
  int saved_in_contact = 0;
  for (const int at : {1, 4, 7, 12, 20, 30, 40, 55}) {
    world.reset(x0);
    for (int i = 0; i < at; ++i) world.step(u[static_cast<std::size_t>(i)], kDt);
    typename TypeParam::Snapshot snapshot;
    ASSERT_TRUE(world.save(snapshot)) << "saved after step " << at;
    saved_in_contact += world.state().hook_contact ? 1 : 0;
    for (unsigned k = 0; k < 3; ++k) {
      roll_out(world, x0, testing::random_inputs(200 + k, kSteps, 2.0));
    }
    world.restore(snapshot);
    ASSERT_TRUE(testing::identical(world.state(), straight[static_cast<std::size_t>(at - 1)]));
    for (int i = at; i < kSteps; ++i) {
      world.step(u[static_cast<std::size_t>(i)], kDt);
      ASSERT_TRUE(testing::identical(world.state(), straight[static_cast<std::size_t>(i)]))
          << "saved after step " << at << ", first difference at step " << i;
    }
  }
  EXPECT_GE(saved_in_contact, 2) << "the test should save while the hook touches the object";
}

TYPED_TEST(WorldConformance, ASaveOnTheFloorFailsAndLeavesTheWorldAlone) {
  typename TypeParam::Params p;
  TypeParam probe;
  const InteractionState hover = probe.hover_state(0.3);
  p.physics.floor_height = hover.body.position.z() - 0.5 * p.geometry.body_height - 0.002;
  TypeParam world(p);
  Vector6d down = Vector6d::Zero();
  down[2] = -2.0;  // the reference sinks: the platform lands on the floor 2 mm below it
  const std::vector<Vector6d> u(20, down);
  const auto straight = roll_out(world, hover, u);
  ASSERT_TRUE(straight[9].unwanted_contact) << "the platform should be on the floor";
  world.reset(hover);
  for (int i = 0; i < 10; ++i) world.step(u[static_cast<std::size_t>(i)], kDt);
  typename TypeParam::Snapshot snapshot;
  EXPECT_FALSE(world.save(snapshot));
  for (int i = 10; i < 20; ++i) world.step(u[static_cast<std::size_t>(i)], kDt);
  EXPECT_TRUE(testing::identical(world.state(), straight.back()));
}

TYPED_TEST(WorldConformance, CopiesAreIndependent) {
  TypeParam world;
  const InteractionState x0 = engaged(world);
  world.reset(x0);
  const std::vector<Vector6d> u = testing::random_inputs(7, kSteps);
  for (int i = 0; i < 10; ++i) world.step(u[i], kDt);

  TypeParam copy(world);
  EXPECT_TRUE(testing::identical(copy.state(), world.state()));
  const InteractionState frozen = copy.state();
  for (int i = 10; i < kSteps; ++i) world.step(u[i], kDt);
  EXPECT_TRUE(testing::identical(copy.state(), frozen)) << "stepping the original moved the copy";

  // The copy then behaves like any world: its rollouts match the original's.
  const auto from_copy = roll_out(copy, x0, u);
  const auto from_original = roll_out(world, x0, u);
  expect_identical(from_copy, from_original);
  const InteractionState original_end = world.state();
  for (int i = 0; i < 20; ++i) copy.step(u[i], kDt);
  EXPECT_TRUE(testing::identical(world.state(), original_end))
      << "stepping the copy moved the original";
}

TYPED_TEST(WorldConformance, CopyAssignmentAndMoveGiveWorkingWorlds) {
  TypeParam a;
  TypeParam b;
  const InteractionState x0 = engaged(a);
  const std::vector<Vector6d> u = testing::random_inputs(11, 30);
  const auto reference = roll_out(a, x0, u);

  b.reset(a.hover_state(0.5));
  b.step(u[0], kDt);
  b = a;
  EXPECT_TRUE(testing::identical(b.state(), a.state()));
  expect_identical(roll_out(b, x0, u), reference);

  TypeParam moved(std::move(b));
  expect_identical(roll_out(moved, x0, u), reference);
  TypeParam target;
  target = std::move(moved);
  expect_identical(roll_out(target, x0, u), reference);
}

TYPED_TEST(WorldConformance, OutputsAreFiniteAndConsistent) {
  TypeParam world;
  const InteractionState x0 = engaged(world);
  const auto states = roll_out(world, x0, testing::random_inputs(3, kSteps, 2.0));
  const Eigen::Vector3d ee = world.params().geometry.end_effector();
  for (const auto& x : states) {
    ASSERT_TRUE(x.all_finite());
    EXPECT_NEAR((x.body.attitude.transpose() * x.body.attitude - Eigen::Matrix3d::Identity()).norm(),
                0.0, 1e-9);
    EXPECT_NEAR((x.end_effector - (x.body.position + x.body.attitude * ee)).norm(), 0.0, 1e-12);
    EXPECT_NEAR(x.rod_direction.norm(), 1.0, 1e-12);
    EXPECT_NEAR(x.object_normal.norm(), 1.0, 1e-12);
    EXPECT_TRUE(x.hook_force.isZero() || x.hook_contact);
  }
}

TYPED_TEST(WorldConformance, HoversInPlaceAwayFromTheObject) {
  TypeParam world;  // starts at hover_state()
  const InteractionState start = world.state();
  for (int i = 0; i < 200; ++i) world.step(Vector6d::Zero(), kDt);
  const InteractionState& x = world.state();
  EXPECT_LT((x.body.position - start.body.position).norm(), 1e-6);
  EXPECT_FALSE(x.hook_contact);
  EXPECT_FALSE(x.unwanted_contact);
  EXPECT_EQ(x.object_angle, 0.0);
}

TYPED_TEST(WorldConformance, ANonFiniteStartGivesANonFiniteStateNotACrash) {
  TypeParam world;
  InteractionState x = world.hover_state();
  x.reference.position.x() = std::numeric_limits<double>::quiet_NaN();
  world.reset(x);
  world.step(Vector6d::Zero(), kDt);
  EXPECT_FALSE(world.state().all_finite());
  world.step(Vector6d::Zero(), kDt);  // stays broken, quietly
  EXPECT_FALSE(world.state().all_finite());
  world.reset(world.hover_state());
  world.step(Vector6d::Zero(), kDt);
  EXPECT_TRUE(world.state().all_finite());
}

}  // namespace
}  // namespace amppi
