// InteractionWorld<Object>: the closed loop of paper §IV-D with physics instead of free space, as
// an amppi Model. Each planner step integrates the reference (eqs. 12-13), computes the
// impedance wrench (eq. 10) from the Bullet body's state, and steps Bullet with that wrench on the
// AM while it touches the door or valve. Its state is the augmented x~ of eq. (14) plus what the
// costs of eqs. (18)-(21) read: the hook's contact force, the end-effector, the contact flags.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

#include <Eigen/Core>

#include "amppi/bullet/aerial_manipulator.hpp"
#include "amppi/bullet/detail/physics.hpp"
#include "amppi/bullet/interaction_state.hpp"
#include "amppi/control/detail/validation.hpp"
#include "amppi/control/impedance.hpp"
#include "amppi/control/reference.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/control/types.hpp"

namespace amppi {

/// How the closed loop is discretised and what the contacts are made of.
///
/// Substeps: a planner step dt is split into `controller_substeps` controller periods (the
/// wrench is recomputed, then held in F_B), each of `physics_substeps` Bullet steps. The default
/// 15 ms / 4 = 3.75 ms (the paper's r_c = 250 Hz is 4 ms) with one Bullet step per period keeps
/// the hook from passing through the handle bar, a spoke or the rim (all 1 cm collision radius)
/// up to a relative speed of (hook radius + bar radius) / 3.75 ms = 4.7 m/s; the tests sweep it
/// at up to 4 m/s (tests/bullet/tunnelling_test.cpp). Each physics substep halves the step.
struct BulletSettings {
  int controller_substeps = 4;  ///< controller periods per planner step
  int physics_substeps = 1;     ///< Bullet steps per controller period
  int solver_iterations = 10;   ///< sequential-impulse iterations per Bullet step
  double contact_friction = 0.3;  ///< Coulomb friction between the AM and the object
  double floor_friction = 0.5;    ///< Coulomb friction between the AM and the floor
  bool floor = true;              ///< a collision plane z = floor_height (the costs use it anyway)
  double floor_height = 0.0;      ///< [m]

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "BulletSettings";
    if (controller_substeps < 1) {
      detail::fail_parameter(owner, "controller_substeps", detail::to_text(controller_substeps),
                             "at least 1");
    }
    if (physics_substeps < 1) {
      detail::fail_parameter(owner, "physics_substeps", detail::to_text(physics_substeps),
                             "at least 1");
    }
    if (solver_iterations < 1) {
      detail::fail_parameter(owner, "solver_iterations", detail::to_text(solver_iterations),
                             "at least 1");
    }
    if (!(std::isfinite(contact_friction) && contact_friction >= 0.0)) {
      detail::fail_parameter(owner, "contact_friction", detail::to_text(contact_friction),
                             "finite and >= 0");
    }
    if (!(std::isfinite(floor_friction) && floor_friction >= 0.0)) {
      detail::fail_parameter(owner, "floor_friction", detail::to_text(floor_friction),
                             "finite and >= 0");
    }
    if (!std::isfinite(floor_height)) {
      detail::fail_parameter(owner, "floor_height", detail::to_text(floor_height), "finite");
    }
  }
};

/// Everything an InteractionWorld is built from. `ObjectParams` is DoorParams or ValveParams.
template <class ObjectParams>
struct InteractionWorldParams {
  RigidBodyParams body;                                   ///< Table I mass and inertia
  ImpedanceParams impedance = ImpedanceParams::paper();   ///< Table I gains, J_v = J
  AerialManipulatorGeometry geometry;                     ///< AM collision shapes, F_B
  BulletSettings physics;                                 ///< substeps, friction, floor
  ObjectParams object;                                    ///< the door or valve

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    body.validate();
    impedance.validate();
    geometry.validate();
    physics.validate();
    object.validate();
  }
};

/// An amppi Model: the impedance-controlled AM and one articulated object in a Bullet world.
///
/// `Object` (DoorBody or ValveBody) owns the object's shapes, body and hinge;
/// use the aliases DoorWorld and ValveWorld.
///
/// step(a_r, dt), like FreeFlightModel::step: the reference's feedforward becomes a_r; then in
/// each of the controller periods h_c = dt / controller_substeps the controller reads the body
/// and the reference and computes w_c (eq. 10), w_c is applied (held in F_B) over the period's
/// Bullet steps, and the reference advances by h_c (eqs. 12-13).
///
/// Exactness: reset(x) puts both bodies at x and forgets every cached contact; a rollout after
/// it is bit-identical to the same rollout in a freshly built world. A copy builds its own world
/// from the same parameters and starts from the original's state() (it has the same state, but
/// not the original's cached contacts). Copies share nothing mutable, so one per thread is safe.
/// A moved-from world may only be assigned to or destroyed.
template <class Object>
class InteractionWorld {
 public:
  /// x~ of eq. (14) plus the outputs the costs read.
  using State = InteractionState;
  using Input = Vector6d;  ///< a_r = [linear in F_W; angular in the reference body frame]
  /// Body, impedance, geometry, physics and object parameters.
  using Params = InteractionWorldParams<typename Object::Params>;

  /// Builds the world and starts from hover_state(). Throws std::invalid_argument for invalid
  /// parameters.
  explicit InteractionWorld(const Params& params = {})
      : params_((params.validate(), params)),
        controller_(params.body, params.impedance),
        scene_(std::make_unique<Scene>(params_)) {
    reset(hover_state());
  }

  /// Builds a new world with other's parameters and state (see the class comment).
  InteractionWorld(const InteractionWorld& other)
      : params_(other.params_),
        controller_(other.controller_),
        scene_(std::make_unique<Scene>(params_)) {
    reset(other.state_);
    state_ = other.state_;
  }
  /// Builds a copy (as the copy constructor) and moves it in.
  InteractionWorld& operator=(const InteractionWorld& other) {
    if (this != &other) *this = InteractionWorld(other);
    return *this;
  }
  /// Takes over the world; the moved-from one may only be assigned to or destroyed.
  InteractionWorld(InteractionWorld&&) noexcept = default;
  /// Takes over the world, as the move constructor.
  InteractionWorld& operator=(InteractionWorld&&) noexcept = default;
  ~InteractionWorld() = default;

  /// Starts from x exactly (see the class comment).
  void reset(const State& x) {
    Scene& s = *scene_;
    s.core.forget_history();
    s.manipulator.set_state(x.body);
    s.object.set_state(x.object_angle, x.object_rate);
    state_.body = x.body;
    state_.reference = x.reference;
    state_.object_angle = x.object_angle;
    state_.object_rate = x.object_rate;
    state_.hook_force.setZero();
    state_.hook_contact = false;
    state_.unwanted_contact = false;
    state_.platform_contact = false;
    state_.rod_contact = false;
    state_.floor_contact = false;
    state_.unwanted_clearance = State::kClearanceHorizon;
    broken_ = !(x.body.position.allFinite() && x.body.attitude.allFinite() &&
                x.body.linear_velocity.allFinite() && x.body.angular_velocity.allFinite() &&
                std::isfinite(x.object_angle) && std::isfinite(x.object_rate));
    update_geometry();
  }

  /// Everything a later step() reads (SnapshotModel): the state, both bodies as Bullet has
  /// them, the cached contacts between the AM and the object, the solver's seed. It refers to
  /// nothing in the world, but only the world that saved it can be restored from it.
  struct Snapshot {
    State state;                                  ///< state() at the save
    bool broken = false;                          ///< whether the simulation had broken down
    bullet_detail::BodySnapshot manipulator;      ///< the AM's Bullet body
    bullet_detail::BodySnapshot object;           ///< the object's body and joint angle
    bullet_detail::PhysicsCore::History history;  ///< cached contacts, solver seed
  };

  /// Saves the world into s (SnapshotModel); false while the AM touches the floor, whose
  /// contacts cannot be put back (the solver then rolls out from x0). Allocates only at its
  /// first call on a given s.
  bool save(Snapshot& s) const {
    const Scene& scene = *scene_;
    if (!scene.core.save_history(*scene.object_pair, s.history)) return false;
    s.state = state_;
    s.broken = broken_;
    scene.manipulator.save(s.manipulator);
    scene.object.integrator().save(s.object);
    return true;
  }

  /// Back to the moment this world's save(s) returned true: every step() after this gives, to
  /// the bit, what it gave after the save.
  void restore(const Snapshot& s) {
    Scene& scene = *scene_;
    scene.core.restore_history(*scene.object_pair, s.history);
    scene.manipulator.restore(s.manipulator);
    scene.object.integrator().restore(s.object);
    state_ = s.state;
    broken_ = s.broken;
  }

  /// One planner step of length dt under a_r (eq. 15). Once the simulation has broken down
  /// (a non-finite wrench or state), the state stays NaN until the next reset.
  void step(const Input& a_r, double dt) {
    if (broken_) return;
    Scene& s = *scene_;
    const int periods = params_.physics.controller_substeps;
    const int substeps = params_.physics.physics_substeps;
    const double h_c = dt / periods;
    const double h = h_c / substeps;
    Tally tally;
    state_.reference.acceleration = a_r;
    for (int k = 0; k < periods; ++k) {
      const Vector6d w = controller_.wrench(state_.body, state_.reference);
      if (!w.allFinite()) return break_down();
      for (int j = 0; j < substeps; ++j) s.substep(w, h, tally);
      s.manipulator.get_state(state_.body);
      ReferenceIntegrator::step(state_.reference, a_r, h_c);
    }
    read_back(tally, dt);
  }

  /// The current state x~.
  const State& state() const { return state_; }
  /// The parameters given at construction.
  const Params& params() const { return params_; }
  /// The impedance controller of eq. (10) that step() runs.
  const ImpedanceController& controller() const { return controller_; }

  /// A state hovering in front of the object at rest, the reference on it: the rod points at
  /// the handle (door) or over the rim (valve), `distance` between the hook and the object.
  State hover_state(double distance = 0.3) const {
    State x;
    scene_->object.hover_pose(params_.geometry, distance, x.body.position, x.body.attitude);
    x.reference.position = x.body.position;
    x.reference.attitude = x.body.attitude;
    return x;
  }

  /// The world as a plant driven from outside (runtime::Plant): one Bullet step of h under the
  /// command wrench w_c ([force; torque] in F_B) from an external controller, with an external
  /// force `ee_force` (F_W) on the hook tip, e.g. a disturbance. The reference is not touched;
  /// the rest of state() is updated as by step() (the hook force averaged over h).
  void step_wrench(const Vector6d& w_c, const Eigen::Vector3d& ee_force, double h) {
    if (broken_) return;
    Scene& s = *scene_;
    if (!ee_force.isZero()) {
      btRigidBody& am = s.manipulator.body();
      const btVector3 arm = am.getWorldTransform().getBasis() *
                            bullet_detail::to_bt(params_.geometry.end_effector());
      am.applyForce(bullet_detail::to_bt(ee_force), arm);
    }
    Tally tally;
    s.substep(w_c, h, tally);
    s.manipulator.get_state(state_.body);
    read_back(tally, h);
  }

  /// Raw physics, for benchmarks and tests: `steps` Bullet steps of h with the wrench w
  /// ([force; torque] in F_B) on the AM, no controller and no state update. Call reset() after.
  void step_physics(const Vector6d& w, double h, int steps) {
    Tally tally;
    for (int i = 0; i < steps; ++i) scene_->substep(w, h, tally);
  }

  /// The AM's state as Bullet has it now (after step_physics, state() is stale).
  RigidBodyState body_state() const {
    RigidBodyState x;
    scene_->manipulator.get_state(x);
    return x;
  }

  /// The object's Bullet description (hinge axis, handle or rim geometry), for tests and plots.
  const Object& object() const { return scene_->object; }

 private:
  /// What the contacts did over one planner step.
  struct Tally {
    btVector3 hook_impulse{0.0, 0.0, 0.0};  // on the object, by the hook
    bool hook_contact = false;
    bool platform_contact = false;  // on the object
    bool rod_contact = false;       // on the object
    bool floor_contact = false;     // any part
    btScalar unwanted_clearance = State::kClearanceHorizon;  // platform or rod to the object
  };

  /// All Bullet objects of one world, at stable addresses (Bullet keeps pointers between them).
  struct Scene {
    bullet_detail::PhysicsCore core;
    bullet_detail::ManipulatorBody manipulator;
    Object object;
    btStaticPlaneShape floor_shape;
    btCollisionObject floor;
    bool has_floor;
    bullet_detail::CompoundPairAlgorithm* object_pair = nullptr;  // the AM against the object

    explicit Scene(const Params& p)
        : core(p.body.gravity, p.physics.solver_iterations),
          manipulator(p.geometry, p.body),
          object(p.object, p.physics.contact_friction),
          floor_shape(btVector3(0.0, 0.0, 1.0), p.physics.floor_height),
          has_floor(p.physics.floor) {
      bullet_detail::SteppedWorld& world = core.world();
      world.addRigidBody(&manipulator.body());
      world.addRigidBody(&object.body());
      world.addConstraint(&object.joint(), true);
      world.set_dynamic_bodies(&manipulator.body(), &object.body(), &object.integrator());
      // Both are compounds: the pair is amppi's CompoundPairAlgorithm (physics.hpp).
      object_pair = static_cast<bullet_detail::CompoundPairAlgorithm*>(
          core.add_pair(manipulator.body(), object.body()));
      floor.setCollisionShape(&floor_shape);
      floor.setUserIndex(bullet_detail::kFloor);
      floor.setFriction(p.physics.floor_friction);
      floor.setRestitution(0.0);
      if (has_floor) {
        world.addCollisionObject(&floor, btBroadphaseProxy::StaticFilter,
                                 btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter);
        core.add_pair(manipulator.body(), floor);
      }
    }
    Scene(const Scene&) = delete;
    Scene& operator=(const Scene&) = delete;
    ~Scene() {
      bullet_detail::SteppedWorld& world = core.world();
      if (has_floor) world.removeCollisionObject(&floor);
      world.removeConstraint(&object.joint());
      world.removeRigidBody(&object.body());
      world.removeRigidBody(&manipulator.body());
    }

    /// One Bullet step of h under the body-frame wrench w, then the contacts' bookkeeping.
    void substep(const Vector6d& w, double h, Tally& tally) {
      btRigidBody& am = manipulator.body();
      const btMatrix3x3& r_b = am.getWorldTransform().getBasis();
      am.applyCentralForce(r_b * btVector3(w[0], w[1], w[2]));
      am.applyTorque(r_b * btVector3(w[3], w[4], w[5]));
      object.before_substep(h);
      bullet_detail::SteppedWorld& world = core.world();
      world.applyGravity();
      world.single_step(h);
      world.clearForces();
      count_contacts(tally);
    }

    void count_contacts(Tally& tally) const {
      const bullet_detail::SteppedWorld& world = core.world();
      for (int i = 0; i < world.solved_manifold_count(); ++i) {
        const btPersistentManifold& m = world.solved_manifold(i);
        const int index0 = m.getBody0()->getUserIndex();
        const int index1 = m.getBody1()->getUserIndex();
        const bool am_first = index0 == bullet_detail::kManipulator;
        if (!am_first && index1 != bullet_detail::kManipulator) continue;
        const int other = am_first ? index1 : index0;
        for (int c = 0; c < m.getNumContacts(); ++c) {
          const btManifoldPoint& p = m.getContactPoint(c);
          const bool touching = p.m_appliedImpulse > 0.0 || p.m_appliedImpulseLateral1 != 0.0 ||
                                p.getDistance() < 0.0;
          const int part = am_first ? p.m_index0 : p.m_index1;
          if (other == bullet_detail::kObject && part == bullet_detail::kHook) {
            // The impulse on body 0 is +normal (normal on body 1, pointing to body 0) plus
            // friction along the first lateral direction (the only one solved).
            const btVector3 on_body0 = p.m_normalWorldOnB * p.m_appliedImpulse +
                                       p.m_lateralFrictionDir1 * p.m_appliedImpulseLateral1;
            tally.hook_impulse += am_first ? -on_body0 : on_body0;
            tally.hook_contact = tally.hook_contact || touching;
          } else {
            if (touching) {
              if (other != bullet_detail::kObject) {
                tally.floor_contact = true;
              } else if (part == bullet_detail::kPlatform) {
                tally.platform_contact = true;
              } else {
                tally.rod_contact = true;  // kRod: the hook's part went to the branch above
              }
            }
            if (other == bullet_detail::kObject) {
              const btScalar gap = touching ? btScalar(0) : std::max(p.getDistance(), btScalar(0));
              tally.unwanted_clearance = std::min(tally.unwanted_clearance, gap);
            }
          }
        }
      }
    }
  };

  static Eigen::Vector3d to_eigen(const btVector3& v) { return bullet_detail::to_eigen(v); }

  /// The derived fields of the state, from the body pose and the object.
  /// After the Bullet steps of `duration`: the object's state, the hook's average contact
  /// force and the contact flags into state_, then the derived geometry.
  void read_back(const Tally& tally, double duration) {
    const Scene& s = *scene_;
    state_.object_angle = s.object.angle();
    state_.object_rate = s.object.rate();
    state_.hook_force = to_eigen(tally.hook_impulse) / duration;
    state_.hook_contact = tally.hook_contact;
    state_.platform_contact = tally.platform_contact;
    state_.rod_contact = tally.rod_contact;
    state_.floor_contact = tally.floor_contact;
    state_.unwanted_contact = tally.platform_contact || tally.rod_contact || tally.floor_contact;
    state_.unwanted_clearance = tally.unwanted_clearance;
    update_geometry();
    if (!state_.all_finite()) break_down();
  }

  void update_geometry() {
    const AerialManipulatorGeometry& g = params_.geometry;
    const Eigen::Matrix3d& r_b = state_.body.attitude;
    const Eigen::Vector3d& r = state_.body.position;
    state_.end_effector = r + r_b * g.end_effector();
    state_.rod_direction = r_b.col(0);
    state_.object_point = scene_->object.closest_point(state_.end_effector);
    state_.object_normal = scene_->object.normal();
    state_.object_motion = scene_->object.motion_at(state_.object_point);
    // Lowest point of the platform cylinder (axis z_B), of the hook tip and of the rod's end.
    const double axis_z = r_b(2, 2);
    const double platform =
        r.z() - 0.5 * g.body_height * std::abs(axis_z) -
        g.body_radius * std::sqrt(std::max(0.0, 1.0 - axis_z * axis_z));
    const double hook = state_.end_effector.z() - g.rod_radius;
    const double rod_end = r.z() + g.rod_length * r_b(2, 0) - g.rod_radius;
    state_.floor_clearance =
        std::min(platform, std::min(hook, rod_end)) - params_.physics.floor_height;
  }

  void break_down() {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    broken_ = true;
    state_.body.position.setConstant(nan);
    state_.body.linear_velocity.setConstant(nan);
    state_.object_angle = nan;
    state_.object_rate = nan;
    state_.hook_force.setConstant(nan);
    state_.end_effector.setConstant(nan);
    state_.floor_clearance = nan;
  }

  Params params_;
  ImpedanceController controller_;
  std::unique_ptr<Scene> scene_;
  State state_;
  bool broken_ = false;
};

}  // namespace amppi
