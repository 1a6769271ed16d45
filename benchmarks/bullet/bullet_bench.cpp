// Speed of the Bullet door and valve worlds (issue 4's targets):
// - one planner step (15 ms: four 3.75 ms Bullet steps) of raw Bullet against the closed-loop
//   model step, free and in contact; the model should add <= 10 %. "Raw" is this world's own
//   Bullet stepping replaying the closed loop's wrenches (BM_RawBulletStep: the same physics
//   without the controller, the reference and the state) and, for scale, a stock Bullet world
//   of the same door scene (btDbvtBroadphase, btHingeConstraint, stepSimulation, a fixed wrench:
//   BM_StockBulletStep);
// - the solver's rollouts per second on the door model at K = 20, 100, 1000, 1 and 2 threads
//   (>= 1.8x from 1 to 2 threads);
// - the paper's configuration, 20 rollouts x 10 iterations x 66 steps per update with the hook
//   engaged behind the handle: median time per update (<= 50 ms on 2 threads; issue 17: <= 25 ms
//   and >= 1.8x over 1 thread), and its speed-up measured in alternating segments
//   (BM_PaperUpdateInterleaved, benchmarks/support/interleaved.hpp).
#include <algorithm>
#include <chrono>
#include <memory>
#include <type_traits>
#include <vector>

#include <benchmark/benchmark.h>

#include "amppi/bullet/door.hpp"
#include "amppi/bullet/valve.hpp"
#include "amppi/core/solver.hpp"
#include "amppi/costs/interaction.hpp"
#include "interleaved.hpp"
#include "scenes.hpp"

namespace {

using namespace amppi;

constexpr double kDt = 0.015;
constexpr int kHorizon = 66;  // a rollout: resets happen as often as in the solver

/// A scene for the step benchmarks: the start, and the body-frame wrench that holds the AM
/// there without a controller (gravity compensation plus the push the impedance spring makes;
/// the stock-Bullet baseline applies it).
struct Scene {
  InteractionState start;
  Vector6d wrench;
};

Vector6d holding_wrench(const InteractionState& x, const RigidBodyParams& body,
                        const ImpedanceParams& impedance) {
  Vector6d w = Vector6d::Zero();
  w.head<3>() = x.body.attitude.transpose() *
                (body.mass * body.gravity * Eigen::Vector3d::UnitZ() +
                 impedance.stiffness.topLeftCorner<3, 3>() *
                     (x.reference.position - x.body.position));
  return w;
}

/// Door: free = hovering 0.3 m in front of the handle; contact = the hook pressing on the panel
/// (as in the static-push test), held there by 3 N.
Scene door_scene(const DoorWorld& world, bool contact) {
  InteractionState x = world.hover_state(0.3);
  if (contact) {
    const DoorParams& d = world.params().object;
    const Eigen::Vector3d tip(0.15, 0.5 * d.thickness + world.params().geometry.rod_radius, 0.6);
    x.body.position =
        d.hinge_position + tip - x.body.attitude * world.params().geometry.end_effector();
    x.reference.position = x.body.position - Eigen::Vector3d(0.0, 0.2, 0.0);
  }
  return {x, holding_wrench(x, world.params().body, world.params().impedance)};
}

/// Valve: free = hovering beside it; contact = the hook pressing a spoke tangentially with 2 N,
/// less than the valve's friction can hold at that radius (0.15 N m < 0.2 N m).
Scene valve_scene(const ValveWorld& world, bool contact) {
  InteractionState x = world.hover_state(0.3);
  if (contact) {
    const double a = 108.0 * 3.141592653589793 / 180.0;
    x = testing::hooked_valve_state(world, a);
    x.reference.position += Eigen::Vector3d(-std::sin(a), std::cos(a), 0.0) * (2.0 / 15.0);
  }
  return {x, holding_wrench(x, world.params().body, world.params().impedance)};
}

template <class World>
Scene make_scene(const World& w, bool contact) {
  if constexpr (std::is_same_v<World, DoorWorld>) {
    return door_scene(w, contact);
  } else {
    return valve_scene(w, contact);
  }
}

/// The wrenches of a closed-loop rollout from the scene's start under a_r = 0, one per
/// controller period, computed outside the model from Bullet's state (the model's loop, written
/// out): replaying them through step_physics is the model's Bullet work without its controller.
template <class World>
std::vector<Vector6d> closed_loop_wrenches(const World& prototype, const InteractionState& start) {
  World world(prototype);
  world.reset(start);
  const int periods = world.params().physics.controller_substeps;
  const int substeps = world.params().physics.physics_substeps;
  const double h_c = kDt / periods;
  ReferenceState reference = start.reference;
  reference.acceleration.setZero();
  std::vector<Vector6d> wrenches;
  for (int i = 0; i < kHorizon * periods; ++i) {
    wrenches.push_back(world.controller().wrench(world.body_state(), reference));
    world.step_physics(wrenches.back(), h_c / substeps, substeps);
    ReferenceIntegrator::step(reference, Vector6d::Zero(), h_c);
  }
  return wrenches;
}

/// Raw Bullet: the Bullet steps of one planner step, replaying the closed loop's wrenches.
template <class World>
void BM_RawBulletStep(benchmark::State& state) {
  World world;
  const Scene scene = make_scene(world, state.range(0) != 0);
  const std::vector<Vector6d> wrenches = closed_loop_wrenches(world, scene.start);
  const int periods = world.params().physics.controller_substeps;
  const int substeps = world.params().physics.physics_substeps;
  const double h = kDt / (periods * substeps);
  int i = 0;
  world.reset(scene.start);
  for (auto _ : state) {
    if (++i == kHorizon) {
      world.reset(scene.start);
      i = 0;
    }
    for (int k = 0; k < periods; ++k) world.step_physics(wrenches[i * periods + k], h, substeps);
  }
  state.SetItemsProcessed(state.iterations());
}

/// The closed-loop model step: reference integrator, impedance law, the same Bullet steps.
template <class World>
void BM_ModelStep(benchmark::State& state) {
  World world;
  const Scene scene = make_scene(world, state.range(0) != 0);
  int i = 0;
  world.reset(scene.start);
  bool contact = false;
  for (auto _ : state) {
    if (++i == kHorizon) {
      world.reset(scene.start);
      i = 0;
    }
    world.step(Vector6d::Zero(), kDt);
    contact = contact || world.state().hook_contact;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["hook_contact"] = contact ? 1.0 : 0.0;
}

/// The same door scene built the stock way: btDbvtBroadphase, the island manager, the panel's
/// centre of mass at its centre and a btHingeConstraint (limits 0..90 deg, friction as its
/// motor), stepped by stepSimulation(15 ms, 4, 3.75 ms) under the fixed wrench.
class StockDoorScene {
 public:
  explicit StockDoorScene(const DoorWorld& reference)
      : dispatcher_(&configuration_),
        world_(&dispatcher_, &broadphase_, &solver_, &configuration_),
        platform_(btVector3(0.2, 0.2, 0.15)),
        rod_(0.0075, 0.6 - 0.0075 - 0.2),
        hook_(0.0075, 0.05),
        panel_(btVector3(0.18, 0.009, 0.375)),
        bar_(0.01, 0.16),
        leg_(0.008, 0.057),
        floor_shape_(btVector3(0, 0, 1), 0.0) {
    const DoorParams& d = reference.params().object;
    world_.setGravity(btVector3(0, 0, -9.81));
    btTransform t = btTransform::getIdentity();
    am_shape_.addChildShape(t, &platform_);
    t.setOrigin(btVector3(0.5 * (0.6 - 0.0075 + 0.2), 0, 0));
    am_shape_.addChildShape(t, &rod_);
    t.setOrigin(btVector3(0.6, 0, -0.025));
    am_shape_.addChildShape(t, &hook_);
    am_ = std::make_unique<btRigidBody>(
        btRigidBody::btRigidBodyConstructionInfo(4.4, nullptr, &am_shape_, btVector3(0.07, 0.08, 0.15)));
    // Door body at the panel's centre; handle relative to it.
    const Eigen::Vector3d centre(0.5 * d.width, 0.0, 0.5 * d.height);
    const Eigen::Vector3d bottom = d.handle_bottom_in_door_frame() - centre;
    t.setIdentity();
    door_shape_.addChildShape(t, &panel_);
    t.setOrigin(btVector3(bottom.x(), bottom.y(), bottom.z() + 0.08));
    door_shape_.addChildShape(t, &bar_);
    t.setOrigin(btVector3(bottom.x(), 0.009 + 0.0285, bottom.z()));
    door_shape_.addChildShape(t, &leg_);
    t.setOrigin(btVector3(bottom.x(), 0.009 + 0.0285, bottom.z() + 0.16));
    door_shape_.addChildShape(t, &leg_);
    const double m = d.mass;
    door_ = std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(
        m, nullptr, &door_shape_,
        btVector3(m / 12 * (0.018 * 0.018 + 0.75 * 0.75), m / 12 * (0.36 * 0.36 + 0.75 * 0.75),
                  m / 12 * (0.36 * 0.36 + 0.018 * 0.018))));
    door_pose_ = btTransform(btMatrix3x3::getIdentity(),
                             bullet_detail::to_bt(d.hinge_position + centre));
    door_->setWorldTransform(door_pose_);
    door_->setFriction(0.3);
    am_->setActivationState(DISABLE_DEACTIVATION);
    door_->setActivationState(DISABLE_DEACTIVATION);
    hinge_ = std::make_unique<btHingeConstraint>(
        *door_, bullet_detail::to_bt(-centre), btVector3(0, 0, 1));
    hinge_->setLimit(0.0, d.max_angle);
    hinge_->enableAngularMotor(true, 0.0, d.hinge_friction * 0.00375);
    floor_.setCollisionShape(&floor_shape_);
    world_.addRigidBody(am_.get());
    world_.addRigidBody(door_.get());
    world_.addConstraint(hinge_.get(), true);
    world_.addCollisionObject(&floor_);
  }
  ~StockDoorScene() {
    world_.removeCollisionObject(&floor_);
    world_.removeConstraint(hinge_.get());
    world_.removeRigidBody(door_.get());
    world_.removeRigidBody(am_.get());
  }

  void reset(const InteractionState& x) {
    am_->setWorldTransform(bullet_detail::to_bt(x.body.attitude, x.body.position));
    am_->setLinearVelocity(btVector3(0, 0, 0));
    am_->setAngularVelocity(btVector3(0, 0, 0));
    door_->setWorldTransform(door_pose_);
    door_->setLinearVelocity(btVector3(0, 0, 0));
    door_->setAngularVelocity(btVector3(0, 0, 0));
  }
  void step(const Vector6d& w) {
    const btMatrix3x3& r = am_->getWorldTransform().getBasis();
    am_->applyCentralForce(r * btVector3(w[0], w[1], w[2]));
    am_->applyTorque(r * btVector3(w[3], w[4], w[5]));
    world_.stepSimulation(kDt, 4, kDt / 4);
  }

 private:
  btDefaultCollisionConfiguration configuration_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  btCylinderShapeZ platform_;
  btCapsuleShapeX rod_;
  btCapsuleShapeZ hook_;
  btCompoundShape am_shape_;
  btBoxShape panel_;
  btCapsuleShapeZ bar_;
  btCapsuleShape leg_;
  btCompoundShape door_shape_;
  btStaticPlaneShape floor_shape_;
  btCollisionObject floor_;
  btTransform door_pose_;
  std::unique_ptr<btRigidBody> am_, door_;
  std::unique_ptr<btHingeConstraint> hinge_;
};

void BM_StockBulletStep(benchmark::State& state) {
  const DoorWorld world;
  const Scene scene = door_scene(world, state.range(0) != 0);
  auto stock = std::make_unique<StockDoorScene>(world);
  int i = 0;
  stock->reset(scene.start);
  for (auto _ : state) {
    if (++i == kHorizon) {
      stock->reset(scene.start);
      i = 0;
    }
    stock->step(scene.wrench);
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_StockBulletStep)->ArgName("contact")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_RawBulletStep, DoorWorld)->ArgName("contact")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ModelStep, DoorWorld)->ArgName("contact")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_RawBulletStep, ValveWorld)->ArgName("contact")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(BM_ModelStep, ValveWorld)->ArgName("contact")->Arg(0)->Arg(1);

/// The authors' solver settings (reference.md): variance 0.25 / 0.75, door bounds, h = 20,
/// 30 % caching, Savitzky-Golay window 21, order 1.
SolverConfig paper_config(int rollouts, int iterations, int threads) {
  SolverConfig c;
  c.rollouts = rollouts;
  c.steps = kHorizon;
  c.dt = kDt;
  c.iterations = iterations;
  c.threads = threads;
  c.noise_std = (Eigen::VectorXd(6) << 0.5, 0.5, 0.5, 0.866, 0.866, 0.866).finished();
  c.input_min = (Eigen::VectorXd(6) << -2, -2, -2, -3, -3, -3).finished();
  c.input_max = -c.input_min;
  c.weighting = Weighting::range_normalized;
  c.inverse_temperature = 20.0;
  c.caching_fraction = 0.3;
  c.smoothing_window = 21;
  c.smoothing_order = 1;
  return c;
}

/// Rollouts per second on the door model, from the hook engaged behind the handle.
void BM_DoorSolverRollouts(benchmark::State& state) {
  const int rollouts = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  DoorWorld model;
  const InteractionState x0 = testing::hooked_door_state(model);
  model.reset(x0);
  Solver<DoorWorld, DoorCost> solver(model, DoorCost{}, paper_config(rollouts, 1, threads));
  double t = 0.0;
  for (auto _ : state) {
    solver.update(x0, t);
    benchmark::DoNotOptimize(solver.inputs().data());
    t += kDt;
  }
  // The noise-free slot and the cache are rolled out too, after a shift: all K are simulated.
  state.counters["rollouts/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * rollouts, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DoorSolverRollouts)
    ->ArgNames({"K", "threads"})
    ->Args({20, 1})->Args({20, 2})
    ->Args({100, 1})->Args({100, 2})
    ->Args({1000, 1})->Args({1000, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

/// The door world without its SnapshotModel members: every rollout simulates the held steps
/// from x0 itself, as before the solver shared them (the same plans to the bit).
struct DoorWorldFromX0 {
  using State = InteractionState;
  using Input = Vector6d;
  DoorWorld world;
  void reset(const State& x) { world.reset(x); }
  void step(const Input& u, double dt) { world.step(u, dt); }
  const State& state() const { return world.state(); }
};
static_assert(SnapshotModel<DoorWorld> && !SnapshotModel<DoorWorldFromX0>);

/// The paper's update: 20 rollouts x 10 iterations x 66 steps from the hook engaged behind the
/// handle, the planner running as in the loop (a new update every 0.1 s of plan time from the
/// same start, so the warm start shifts and the cache is re-simulated). Reports the median and
/// the 90th percentile of the update time over the iterations. grip: 0, the hook rolled in
/// between the standoffs (the paper's insertion); 1, dropped in behind the bar's top (the door
/// example's); 2, pulling the handle, in contact from the first step (the door example's
/// interaction). snapshots: 1, the held steps (7 of 66) simulated once per worker and update
/// (SnapshotModel); 0, by every rollout.
// GCC 12 reports DoorCost's disengaged std::optional<Eigen::Vector3d> as maybe read
// uninitialized when the solver copies the cost (a known false positive of optional's copy).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
template <class World>
void paper_update(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  World model;
  DoorWorld& world = [&]() -> DoorWorld& {
    if constexpr (std::is_same_v<World, DoorWorld>) {
      return model;
    } else {
      return model.world;
    }
  }();
  const InteractionState x0 = state.range(1) == 0   ? testing::hooked_door_state(world)
                              : state.range(1) == 1 ? testing::dropped_in_door_state(world)
                                                    : testing::pulling_door_state(world);
  model.reset(x0);
  Solver<World, DoorCost> solver(model, DoorCost{}, paper_config(20, 10, threads));
  std::vector<double> ms;
  ms.reserve(1000);
  double t = 0.0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    solver.update(x0, t, t + 0.1);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
    benchmark::DoNotOptimize(solver.inputs().data());
    t += 0.1;
  }
  std::sort(ms.begin(), ms.end());
  state.counters["median_ms"] = ms[ms.size() / 2];
  state.counters["p90_ms"] = ms[ms.size() * 9 / 10];
  state.counters["contact"] = solver.rollout()[kHorizon / 2].hook_contact ? 1.0 : 0.0;
}

/// BM_PaperUpdate's issue-17 case (grip 1, snapshots 1) on 1 thread pinned to each CPU and on
/// `threads` threads, in alternating segments of 2 + 6 updates (run_interleaved, ~0.85 s a
/// round): the speed-up over the fastest CPU and the CPUs' bound, with the host's drift taken
/// out. Segments of 1 + 3 read the 2-thread update at 23.9 ms where BM_PaperUpdate read 22.7
/// (the workers' Bullet worlds not yet back in their caches after the 1-thread segments); 2 + 6
/// read 22.4 ms.
void BM_PaperUpdateInterleaved(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  DoorWorld model;
  const InteractionState x0 = testing::dropped_in_door_state(model);
  model.reset(x0);
  Solver<DoorWorld, DoorCost> one(model, DoorCost{}, paper_config(20, 10, 1));
  Solver<DoorWorld, DoorCost> many(model, DoorCost{}, paper_config(20, 10, threads));
  double t_one = 0.0, t_many = 0.0;  // each solver's plan time, 0.1 s an update
  const auto update = [&](Solver<DoorWorld, DoorCost>& solver, double& t) {
    solver.update(x0, t, t + 0.1);
    benchmark::DoNotOptimize(solver.inputs().data());
    t += 0.1;
  };
  amppi::benchmarks::run_interleaved(
      state, threads, [&] { update(one, t_one); }, [&] { update(many, t_many); },
      {.warm = 2, .timed = 6, .unit = benchmark::kMillisecond});
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
void BM_PaperUpdate(benchmark::State& state) {
  if (state.range(2) == 1) {
    paper_update<DoorWorld>(state);
  } else {
    paper_update<DoorWorldFromX0>(state);
  }
}
BENCHMARK(BM_PaperUpdate)->ArgNames({"threads", "grip", "snapshots"})
    ->Args({1, 0, 1})->Args({2, 0, 1})->Args({1, 1, 1})->Args({2, 1, 1})
    ->Args({1, 1, 0})->Args({2, 1, 0})
    ->Args({1, 2, 1})->Args({2, 2, 1})->Args({1, 2, 0})->Args({2, 2, 0})
    ->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_PaperUpdateInterleaved)->ArgNames({"threads"})->Arg(2)
    ->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(8.0);

}  // namespace
BENCHMARK_MAIN();
