// A rollout step (and a snapshot's save and restore) allocates nothing once the world has seen
// contacts of each kind: Bullet's own allocations (counted through btAlignedAllocSetCustom) and
// C++ ones (a counting operator new).
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "scenes.hpp"

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

void* counted_malloc(std::size_t size) {
  if (counting) ++allocations;
  return std::malloc(size);
}
void counted_free(void* p) { std::free(p); }

}  // namespace

// The replacement pair below is matched (malloc / free); GCC cannot see that through inlining.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t size) {
  if (counting) ++allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace amppi {
namespace {

/// Rolls out u from x0, saving and restoring the world after step 7 as the solver does after
/// the held steps; counts the steps with any contact.
template <class World>
int roll_out(World& world, const InteractionState& x0, const std::vector<Vector6d>& u) {
  static typename World::Snapshot snapshot;  // allocates at its first save only
  world.reset(x0);
  int touching = 0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (i == 7 && world.save(snapshot)) world.restore(snapshot);
    const Vector6d& a = u[i];
    world.step(a, 0.015);
    touching += world.state().hook_contact || world.state().unwanted_contact ? 1 : 0;
  }
  return touching;
}

template <class World>
long allocations_in_rollouts(const InteractionState& x0, const typename World::Params& p = {}) {
  World world(p);
  std::vector<std::vector<Vector6d>> inputs;
  for (unsigned k = 0; k < 40; ++k) inputs.push_back(testing::random_inputs(k, 66, 2.0));
  for (unsigned k = 0; k < 20; ++k) roll_out(world, x0, inputs[k]);  // warm up
  int touching = 0;
  allocations = 0;
  counting = true;
  for (unsigned k = 0; k < 40; ++k) touching += roll_out(world, x0, inputs[k]);  // 20 new
  counting = false;
  EXPECT_GT(touching, 200) << "the rollouts should be in contact much of the time";
  return allocations;
}

TEST(Allocation, RolloutsDoNotAllocateAfterWarmUp) {
  btAlignedAllocSetCustom(counted_malloc, counted_free);
  {
    const DoorWorld door;
    EXPECT_EQ(allocations_in_rollouts<DoorWorld>(testing::pulling_door_state(door)), 0);
    const ValveWorld valve;
    EXPECT_EQ(allocations_in_rollouts<ValveWorld>(testing::pushing_valve_state(valve)), 0);
    // On the floor: the platform resting on a floor raised to just below it.
    DoorWorldParams low;
    const InteractionState hover = door.hover_state(0.3);
    low.physics.floor_height = hover.body.position.z() - 0.5 * low.geometry.body_height - 0.002;
    EXPECT_EQ(allocations_in_rollouts<DoorWorld>(hover, low), 0);
  }
  // The counter works: building a world allocates.
  allocations = 0;
  counting = true;
  { const DoorWorld another; }
  counting = false;
  EXPECT_GT(allocations, 0);
}

}  // namespace
}  // namespace amppi
