// A rollout step (and a snapshot's save and restore) allocates nothing once the world has seen
// contacts of each kind. Every allocation of the process is counted: this executable defines
// the C allocator's entry points (malloc, calloc, realloc, free, aligned_alloc, posix_memalign,
// memalign, valloc, pvalloc), which the dynamic linker then binds for every library, forwarding
// to glibc's own (__libc_malloc, ...). So Bullet's btAlignedAlloc, Eigen's dynamic matrices
// (std::malloc) and every operator new (libstdc++'s, aligned and nothrow ones included, calls
// malloc or aligned_alloc) are counted alike. Sanitizers that replace the allocator themselves
// (AddressSanitizer, ThreadSanitizer) leave no room for this: the test then skips.
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "scenes.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define AMPPI_SANITIZER_ALLOCATOR 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define AMPPI_SANITIZER_ALLOCATOR 1
#endif
#endif

#if defined(__GLIBC__) && !defined(AMPPI_SANITIZER_ALLOCATOR)
#define AMPPI_COUNTS_ALLOCATIONS 1
#endif

namespace {

// Lock-free and constant-initialised: the allocator runs before any constructor, on any thread.
constinit std::atomic<bool> counting{false};
constinit std::atomic<long> allocations{0};

#if defined(AMPPI_COUNTS_ALLOCATIONS)
void count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}
#endif

}  // namespace

#if defined(AMPPI_COUNTS_ALLOCATIONS)
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* __libc_valloc(std::size_t size);
void* __libc_pvalloc(std::size_t size);

void* malloc(std::size_t size) {
  count();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  count();
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
void* memalign(std::size_t alignment, std::size_t size) {
  count();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  count();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr && size != 0) return ENOMEM;
  *out = p;
  return 0;
}
void* valloc(std::size_t size) {
  count();
  return __libc_valloc(size);
}
void* pvalloc(std::size_t size) {
  count();
  return __libc_pvalloc(size);
}
}  // extern "C"
#endif

namespace amppi {
namespace {

/// Whether a world's save() succeeds: always, except while the AM touches the floor.
enum class Saves { yes, no };

/// Rolls out u from x0, saving and restoring the world after step 7 as the solver does after
/// the held steps (a save that fails leaves the world as it is, the solver's path then);
/// counts the steps with any contact.
template <class World>
int roll_out(World& world, const InteractionState& x0, const std::vector<Vector6d>& u,
             Saves saves) {
  static typename World::Snapshot snapshot;  // allocates at its first save only
  world.reset(x0);
  int touching = 0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (i == 7) {
      const bool saved = world.save(snapshot);
      EXPECT_EQ(saved, saves == Saves::yes) << "save() at step 7";
      if (saved) world.restore(snapshot);
    }
    const Vector6d& a = u[i];
    world.step(a, 0.015);
    touching += world.state().hook_contact || world.state().unwanted_contact ? 1 : 0;
  }
  return touching;
}

template <class World>
long allocations_in_rollouts(const InteractionState& x0, Saves saves,
                             const typename World::Params& p = {}) {
  World world(p);
  std::vector<std::vector<Vector6d>> inputs;
  for (unsigned k = 0; k < 40; ++k) inputs.push_back(testing::random_inputs(k, 66, 2.0));
  for (unsigned k = 0; k < 20; ++k) roll_out(world, x0, inputs[k], saves);  // warm up
  int touching = 0;
  allocations = 0;
  counting = true;
  for (unsigned k = 0; k < 40; ++k) touching += roll_out(world, x0, inputs[k], saves);  // 20 new
  counting = false;
  EXPECT_GT(touching, 200) << "the rollouts should be in contact much of the time";
  return allocations;
}

TEST(Allocation, RolloutsDoNotAllocateAfterWarmUp) {
#if !defined(AMPPI_COUNTS_ALLOCATIONS)
  GTEST_SKIP() << "the allocator cannot be counted here (a sanitizer's own, or not glibc)";
#endif
  {
    const DoorWorld door;
    EXPECT_EQ(allocations_in_rollouts<DoorWorld>(testing::pulling_door_state(door), Saves::yes), 0);
    const ValveWorld valve;
    EXPECT_EQ(allocations_in_rollouts<ValveWorld>(testing::pushing_valve_state(valve), Saves::yes), 0);
    // On the floor: the platform resting on a floor raised to just below it (no save then).
    DoorWorldParams low;
    const InteractionState hover = door.hover_state(0.3);
    low.physics.floor_height = hover.body.position.z() - 0.5 * low.geometry.body_height - 0.002;
    EXPECT_EQ(allocations_in_rollouts<DoorWorld>(hover, Saves::no, low), 0);
  }
  // The counter works: building a world allocates, as does a dynamic Eigen vector (through
  // std::malloc) and an over-aligned operator new (through aligned_alloc).
  const auto counted = [](auto&& allocate) {
    allocations = 0;
    counting = true;
    allocate();
    counting = false;
    return allocations.load();
  };
  EXPECT_GT(counted([] { const DoorWorld another; }), 0);
  volatile double sink = 0.0;
  EXPECT_EQ(counted([&] {
              Eigen::VectorXd v = Eigen::VectorXd::Constant(64, 1.0);
              sink = sink + v.sum();
            }),
            1);
  struct alignas(128) OverAligned {
    double x[16];
  };
  // Through a volatile pointer, so that the compiler cannot drop the new-delete pairs.
  static OverAligned* volatile escaped = nullptr;
  EXPECT_EQ(counted([] {
              escaped = new OverAligned{};
              delete escaped;
              escaped = new (std::nothrow) OverAligned{};
              delete escaped;
            }),
            2);
}

}  // namespace
}  // namespace amppi
