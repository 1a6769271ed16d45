// The Bullet machinery under the door and valve worlds: a broadphase with a fixed pair list, a
// dynamics world stepped one internal substep at a time with its contacts solved in a canonical
// order, and Eigen <-> Bullet conversions. Not API: include amppi/bullet/door.hpp or valve.hpp.
//
// Why not Bullet's stock pieces: btDbvtBroadphase, the island manager and the dispatcher's
// manifold array all keep an order that depends on what happened before (pair insertion order,
// tree shape, the round-robin cleanup cursor), and that order decides the order in which the
// constraint solver visits contacts, hence the last bits of every result. A world with two
// bodies needs none of them: its pairs are known when it is built, it is one island, and its
// non-empty manifolds can be sorted by what they connect. With those three replaced, a reset
// that clears the manifolds' cached points makes the next rollout bit-identical to one in a
// freshly built world (tests/bullet/conformance_test.cpp checks it, in
// RolloutAfterThirtyOthersIsBitIdenticalAndMatchesAFreshWorld).
#pragma once

#include <algorithm>
#include <initializer_list>
#include <tuple>
#include <utility>

#include <Eigen/Core>
#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>

#include "amppi/bullet/detail/compound_pair.hpp"

#ifndef BT_USE_DOUBLE_PRECISION
#error "amppi's Bullet worlds need the double-precision Bullet build: link amppi::bullet"
#endif

namespace amppi::bullet_detail {

inline btVector3 to_bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
inline Eigen::Vector3d to_eigen(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
inline btMatrix3x3 to_bt_basis(const Eigen::Matrix3d& m) {
  return {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
}
inline Eigen::Matrix3d to_eigen(const btMatrix3x3& m) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = m[i][j];
  }
  return r;
}
inline btTransform to_bt(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& origin) {
  return btTransform(to_bt_basis(rotation), to_bt(origin));
}

/// Collision-object user indices: which body a manifold touches.
enum BodyIndex : int { kManipulator = 0, kObject = 1, kFloor = 2 };

/// A broadphase that reports a fixed list of pairs, declared once after the bodies are added,
/// and never adds or removes one. The pairs' collision algorithms are made when they are
/// declared and live as long as the world, so a step never allocates; far pairs are skipped by
/// near_callback.
class FixedPairBroadphase final : public btBroadphaseInterface {
 public:
  FixedPairBroadphase() = default;
  FixedPairBroadphase(const FixedPairBroadphase&) = delete;
  FixedPairBroadphase& operator=(const FixedPairBroadphase&) = delete;
  ~FixedPairBroadphase() override {
    for (int i = 0; i < proxies_.size(); ++i) delete proxies_[i];
  }

  btBroadphaseProxy* createProxy(const btVector3& aabb_min, const btVector3& aabb_max,
                                 int /*shape_type*/, void* user, int group, int mask,
                                 btDispatcher* /*dispatcher*/) override {
    auto* proxy = new btBroadphaseProxy(aabb_min, aabb_max, user, group, mask);
    proxy->m_uniqueId = ++last_id_;
    proxies_.push_back(proxy);
    return proxy;
  }
  void destroyProxy(btBroadphaseProxy* proxy, btDispatcher* dispatcher) override {
    pairs_.removeOverlappingPairsContainingProxy(proxy, dispatcher);
    proxies_.remove(proxy);
    delete proxy;
  }
  void setAabb(btBroadphaseProxy* proxy, const btVector3& aabb_min, const btVector3& aabb_max,
               btDispatcher* /*dispatcher*/) override {
    proxy->m_aabbMin = aabb_min;
    proxy->m_aabbMax = aabb_max;
  }
  void getAabb(btBroadphaseProxy* proxy, btVector3& aabb_min, btVector3& aabb_max) const override {
    aabb_min = proxy->m_aabbMin;
    aabb_max = proxy->m_aabbMax;
  }
  void rayTest(const btVector3& /*from*/, const btVector3& /*to*/, btBroadphaseRayCallback& callback,
               const btVector3& /*aabb_min*/, const btVector3& /*aabb_max*/) override {
    for (int i = 0; i < proxies_.size(); ++i) callback.process(proxies_[i]);
  }
  void aabbTest(const btVector3& aabb_min, const btVector3& aabb_max,
                btBroadphaseAabbCallback& callback) override {
    for (int i = 0; i < proxies_.size(); ++i) {
      if (TestAabbAgainstAabb2(aabb_min, aabb_max, proxies_[i]->m_aabbMin, proxies_[i]->m_aabbMax)) {
        callback.process(proxies_[i]);
      }
    }
  }
  void calculateOverlappingPairs(btDispatcher* /*dispatcher*/) override {}
  btOverlappingPairCache* getOverlappingPairCache() override { return &pairs_; }
  const btOverlappingPairCache* getOverlappingPairCache() const override { return &pairs_; }
  void getBroadphaseAabb(btVector3& aabb_min, btVector3& aabb_max) const override {
    aabb_min.setValue(-BT_LARGE_FLOAT, -BT_LARGE_FLOAT, -BT_LARGE_FLOAT);
    aabb_max.setValue(BT_LARGE_FLOAT, BT_LARGE_FLOAT, BT_LARGE_FLOAT);
  }
  void printStats() override {}

  /// Declares that a and b (both already in the world) may touch, and makes their algorithm.
  btCollisionAlgorithm* add_pair(btCollisionObject& a, btCollisionObject& b,
                                 btDispatcher& dispatcher) {
    btBroadphasePair* pair =
        pairs_.addOverlappingPair(a.getBroadphaseHandle(), b.getBroadphaseHandle());
    const auto* first = static_cast<const btCollisionObject*>(pair->m_pProxy0->m_clientObject);
    const auto* second = static_cast<const btCollisionObject*>(pair->m_pProxy1->m_clientObject);
    const btCollisionObjectWrapper w0(nullptr, first->getCollisionShape(), first,
                                      first->getWorldTransform(), -1, -1);
    const btCollisionObjectWrapper w1(nullptr, second->getCollisionShape(), second,
                                      second->getWorldTransform(), -1, -1);
    pair->m_algorithm = dispatcher.findAlgorithm(&w0, &w1, nullptr, BT_CONTACT_POINT_ALGORITHMS);
    return pair->m_algorithm;
  }

 private:
  btHashedOverlappingPairCache pairs_;
  btAlignedObjectArray<btBroadphaseProxy*> proxies_;
  int last_id_ = 0;
};

/// btCollisionDispatcher with room for as many manifolds as its pool holds, so that a new child
/// pair's manifold never grows the array in a step.
class Dispatcher final : public btCollisionDispatcher {
 public:
  Dispatcher(btCollisionConfiguration* configuration, int manifolds)
      : btCollisionDispatcher(configuration) {
    m_manifoldsPtr.reserve(manifolds);
  }
};

/// The narrowphase of a pair whose bounding boxes (grown by Bullet's contact threshold) are
/// apart is skipped, and the pair's cached contacts are dropped: far pairs then cost a box
/// test, not the compound algorithms' child traversal (the AM against the floor plane would
/// otherwise test every child every step). The boxes are the proxies', which
/// SteppedWorld::updateAabbs sets once per substep (a static object's is its box when added).
inline void near_callback(btBroadphasePair& pair, btCollisionDispatcher& dispatcher,
                          const btDispatcherInfo& info) {
  const auto* a = static_cast<const btCollisionObject*>(pair.m_pProxy0->m_clientObject);
  const auto* b = static_cast<const btCollisionObject*>(pair.m_pProxy1->m_clientObject);
  if (b->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE) std::swap(a, b);
  const btScalar margin = gContactBreakingThreshold;
  const btVector3& lo = b->getBroadphaseHandle()->m_aabbMin;
  const btVector3& hi = b->getBroadphaseHandle()->m_aabbMax;
  bool apart = false;
  if (a->getCollisionShape()->getShapeType() == STATIC_PLANE_PROXYTYPE) {
    const auto* plane = static_cast<const btStaticPlaneShape*>(a->getCollisionShape());
    const btTransform& t = a->getWorldTransform();
    const btVector3 n = t.getBasis() * plane->getPlaneNormal();
    const btScalar c = plane->getPlaneConstant() + n.dot(t.getOrigin());
    // The box corner deepest along -n.
    const btVector3 corner(n.x() > 0 ? lo.x() : hi.x(), n.y() > 0 ? lo.y() : hi.y(),
                           n.z() > 0 ? lo.z() : hi.z());
    apart = n.dot(corner) - c > margin;
  } else {
    const btVector3& lo_a = a->getBroadphaseHandle()->m_aabbMin;
    const btVector3& hi_a = a->getBroadphaseHandle()->m_aabbMax;
    const btVector3 grow(margin, margin, margin);
    apart = !TestAabbAgainstAabb2(lo_a - grow, hi_a + grow, lo, hi);
  }
  if (!apart) {
    btCollisionDispatcher::defaultNearCallback(pair, dispatcher, info);
    return;
  }
  for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {
    btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
    if (m->getNumContacts() > 0 && ((m->getBody0() == a && m->getBody1() == b) ||
                                    (m->getBody0() == b && m->getBody1() == a))) {
      m->clearManifold();
    }
  }
}

/// A body as the steps left it: pose, velocities and the pose its world inertia was last
/// computed at (restoring recomputes the inertia there, which gives the same bits).
struct BodySnapshot {
  btTransform pose = btTransform::getIdentity();
  btTransform inertia_pose = btTransform::getIdentity();
  btVector3 linear_velocity{0.0, 0.0, 0.0};
  btVector3 angular_velocity{0.0, 0.0, 0.0};
  double joint_angle = 0.0;  // the object's joint angle (unused for the AM)

  /// Reads body; `inertia_pose` is the caller's to set.
  void save(const btRigidBody& body) {
    pose = body.getWorldTransform();
    linear_velocity = body.getLinearVelocity();
    angular_velocity = body.getAngularVelocity();
  }
  /// Puts body back, with no force.
  void restore(btRigidBody& body) const {
    body.setWorldTransform(inertia_pose);
    body.updateInertiaTensor();
    body.setWorldTransform(pose);
    body.setInterpolationWorldTransform(pose);
    body.setLinearVelocity(linear_velocity);
    body.setAngularVelocity(angular_velocity);
    body.setInterpolationLinearVelocity(linear_velocity);
    body.setInterpolationAngularVelocity(angular_velocity);
    body.clearForces();
    body.setHitFraction(1.0);
  }
};

/// The object's joint, which the world consults before solving and lets integrate the object
/// (the door and the valve only turn about their axis: the angle is advanced directly, which is
/// exact and needs no unwrapping).
class ObjectJoint {
 public:
  /// The joint and its body as they are now, for restore().
  virtual void save(BodySnapshot& s) const = 0;
  /// Back to save(s)'s moment.
  virtual void restore(const BodySnapshot& s) = 0;
  /// Before the solver: whether the object touches the AM this substep; returns how many
  /// constraint rows the joint will give the solver (0 lets the world skip the solver).
  virtual int prepare_rows(bool in_contact) = 0;
  /// After the solver: advance the object's pose (and what the solver did not do) over h.
  virtual void integrate(btScalar h) = 0;

 protected:
  ~ObjectJoint() = default;
};

/// btDiscreteDynamicsWorld's machinery driven one substep at a time by single_step(), which
/// runs collision detection, the constraint solver and the integration, and nothing else: the
/// AABB update sets the two dynamic bodies' boxes, unpadded, for near_callback (the fixed-pair
/// broadphase needs none; the compound algorithms compute their own child bounds), no motion
/// prediction (it only serves continuous collision detection, which is
/// off, and body damping, which is zero), no island or sleeping bookkeeping (bodies never sleep;
/// the world is one island). The non-empty manifolds go to the solver in a canonical order: by
/// the two bodies, then by the compound child indices of their first point (each child pair
/// owns its manifold). With no contact and no joint row (free flight) there is nothing to solve:
/// the bodies' velocities take the step's forces as the solver would give them, without it.
class SteppedWorld final : public btDiscreteDynamicsWorld {
 public:
  SteppedWorld(btCollisionDispatcher* dispatcher, btBroadphaseInterface* broadphase,
               btConstraintSolver* solver, btCollisionConfiguration* configuration)
      : btDiscreteDynamicsWorld(dispatcher, broadphase, solver, configuration),
        collision_dispatcher_(dispatcher) {
    manifolds_.reserve(64);
    bodies_.reserve(2);
  }

  /// The two dynamic bodies, in a fixed order, set once after adding them: the manipulator
  /// (integrated by Bullet) and the object (which integrates itself).
  void set_dynamic_bodies(btRigidBody* manipulator, btRigidBody* object, ObjectJoint* joint) {
    manipulator_ = manipulator;
    object_ = object;
    joint_ = joint;
    bodies_.resize(0);
    bodies_.push_back(manipulator);
    bodies_.push_back(object);
  }

  /// One substep of length h: forces applied so far act over it (callers clear them after).
  /// The pairs are visited in the pair cache's order, as dispatchAllCollisionPairs would.
  void single_step(btScalar h) {
    btDispatcherInfo& info = getDispatchInfo();
    info.m_timeStep = h;
    info.m_stepCount = 0;
    updateAabbs();
    btBroadphasePairArray& pairs = getPairCache()->getOverlappingPairArray();
    for (int i = 0; i < pairs.size(); ++i) near_callback(pairs[i], *collision_dispatcher_, info);
    getSolverInfo().m_timeStep = h;
    solveConstraints(getSolverInfo());
    integrateTransformsInternal(&manipulator_, 1, h);
    joint_->integrate(h);
  }

  /// The manifolds the last substep solved, with the impulses the solver applied.
  int solved_manifold_count() const { return manifolds_.size(); }
  const btPersistentManifold& solved_manifold(int i) const { return *manifolds_[i]; }

  /// Forgets every cached contact point (and with it the solver's warm start).
  void clear_contacts() {
    btDispatcher* dispatcher = getDispatcher();
    for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
      dispatcher->getManifoldByIndexInternal(i)->clearManifold();
    }
    manifolds_.resize(0);
  }

 protected:
  /// The two dynamic bodies' boxes into their proxies, each once per substep.
  void updateAabbs() override {
    for (btRigidBody* body : {manipulator_, object_}) {
      if (body == nullptr) continue;  // before set_dynamic_bodies
      btBroadphaseProxy& proxy = *body->getBroadphaseHandle();
      body->getCollisionShape()->getAabb(body->getWorldTransform(), proxy.m_aabbMin,
                                         proxy.m_aabbMax);
    }
  }

  void solveConstraints(btContactSolverInfo& info) override {
    btDispatcher* dispatcher = getDispatcher();
    manifolds_.resize(0);
    bool object_touched = false;
    for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
      btPersistentManifold* m = dispatcher->getManifoldByIndexInternal(i);
      if (m->getNumContacts() == 0) continue;
      manifolds_.push_back(m);
      object_touched = object_touched || m->getBody0() == object_ || m->getBody1() == object_;
    }
    const int rows = joint_->prepare_rows(object_touched);
    if (manifolds_.size() == 0 && rows == 0) {
      apply_forces(*manipulator_, info.m_timeStep);
      apply_forces(*object_, info.m_timeStep);
      return;
    }
    btPersistentManifold** begin = manifolds_.size() ? &manifolds_[0] : nullptr;
    std::sort(begin, begin + manifolds_.size(), [](const btPersistentManifold* a,
                                                   const btPersistentManifold* b) {
      return key(*a) < key(*b);
    });
    btTypedConstraint** constraints = m_constraints.size() ? &m_constraints[0] : nullptr;
    m_constraintSolver->prepareSolve(bodies_.size(), manifolds_.size());
    m_constraintSolver->solveGroup(&bodies_[0], bodies_.size(), begin, manifolds_.size(),
                                   constraints, m_constraints.size(), info, m_debugDrawer,
                                   dispatcher);
    m_constraintSolver->allSolved(info, m_debugDrawer);
  }

 private:
  /// What btSequentialImpulseConstraintSolver does to a body with no constraint: the external
  /// force and torque impulses (and the implicit gyroscopic term if the body has it), through
  /// the body's linear and angular factors.
  static void apply_forces(btRigidBody& body, btScalar h) {
    btVector3 torque_impulse = body.getTotalTorque() * body.getInvInertiaTensorWorld() * h;
    if (body.getFlags() & BT_ENABLE_GYROSCOPIC_FORCE_IMPLICIT_BODY) {
      torque_impulse += body.computeGyroscopicImpulseImplicit_Body(h);
    }
    body.setLinearVelocity(body.getLinearVelocity() +
                           body.getTotalForce() * body.getInvMass() * h * body.getLinearFactor());
    body.setAngularVelocity(body.getAngularVelocity() + torque_impulse * body.getAngularFactor());
  }

  static std::tuple<int, int, int, int, int, int> key(const btPersistentManifold& m) {
    const btManifoldPoint& p = m.getContactPoint(0);
    return {m.getBody0()->getUserIndex(), m.getBody1()->getUserIndex(), p.m_index0, p.m_index1,
            p.m_partId0, p.m_partId1};
  }

  btCollisionDispatcher* collision_dispatcher_;
  btRigidBody* manipulator_ = nullptr;
  btRigidBody* object_ = nullptr;
  ObjectJoint* joint_ = nullptr;
  btAlignedObjectArray<btCollisionObject*> bodies_;
  btAlignedObjectArray<btPersistentManifold*> manifolds_;
};

/// Collision configuration, dispatcher, broadphase, solver and world, built together and torn
/// down in the right order. Pools are sized for a handful of bodies (Bullet's default of 4096
/// manifolds would cost megabytes per world, and the solver keeps one world per thread).
class PhysicsCore {
 public:
  PhysicsCore(double gravity, int solver_iterations)
      : configuration_(construction_info()),
        dispatcher_(&configuration_, kPoolSize),
        world_(&dispatcher_, &broadphase_, &solver_, &configuration_) {
    dispatcher_.setNearCallback(&near_callback);
    dispatcher_.registerCollisionCreateFunc(COMPOUND_SHAPE_PROXYTYPE, COMPOUND_SHAPE_PROXYTYPE,
                                            &compound_pair_);
    world_.setGravity(btVector3(0.0, 0.0, -gravity));
    world_.setForceUpdateAllAabbs(false);
    btContactSolverInfo& info = world_.getSolverInfo();
    info.m_numIterations = solver_iterations;
    info.m_splitImpulse = 1;
    world_.getDispatchInfo().m_useContinuous = false;
  }
  PhysicsCore(const PhysicsCore&) = delete;
  PhysicsCore& operator=(const PhysicsCore&) = delete;

  SteppedWorld& world() { return world_; }
  const SteppedWorld& world() const { return world_; }
  /// Declares that a and b (both already in the world) may touch; returns their algorithm.
  btCollisionAlgorithm* add_pair(btCollisionObject& a, btCollisionObject& b) {
    return broadphase_.add_pair(a, b, dispatcher_);
  }

  /// Forgets all contacts and the solver's random seed: the state a fresh world starts in.
  void forget_history() {
    world_.clear_contacts();
    solver_.reset();
    world_.getDispatchInfo().m_stepCount = 0;
  }

  /// The cached contacts and the solver's seed, for restore_history.
  struct History {
    CompoundPairAlgorithm::Contacts contacts;
    unsigned long solver_seed = 0;
  };
  /// Saves the contacts of `pair` (an algorithm of this world's dispatcher) into h; false if any
  /// other pair holds contacts too (the AM on the floor: Bullet's compound-plane algorithm frees
  /// and remakes its manifolds, so they cannot be put back).
  bool save_history(const CompoundPairAlgorithm& pair, History& h) const {
    const int saved = pair.save(h.contacts);
    int total = 0;
    for (int i = 0; i < dispatcher_.getNumManifolds(); ++i) {
      total += dispatcher_.getManifoldByIndexInternal(i)->getNumContacts();
    }
    h.solver_seed = solver_.getRandSeed();
    return total == saved;
  }
  /// Back to save_history(pair, h)'s contacts.
  void restore_history(CompoundPairAlgorithm& pair, const History& h) {
    world_.clear_contacts();
    pair.restore(h.contacts);
    solver_.setRandSeed(h.solver_seed);
    world_.getDispatchInfo().m_stepCount = 0;
  }

 private:
  static btDefaultCollisionConstructionInfo construction_info() {
    btDefaultCollisionConstructionInfo info;
    info.m_defaultMaxPersistentManifoldPoolSize = kPoolSize;
    info.m_defaultMaxCollisionAlgorithmPoolSize = kPoolSize;
    info.m_customCollisionAlgorithmMaxElementSize = sizeof(CompoundPairAlgorithm);
    return info;
  }

  /// Manifolds and collision algorithms: at most one per child pair (3 x 20 for the valve).
  static constexpr int kPoolSize = 128;

  CompoundPairAlgorithm::CreateFunc compound_pair_;
  btDefaultCollisionConfiguration configuration_;
  Dispatcher dispatcher_;
  FixedPairBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  SteppedWorld world_;
};

}  // namespace amppi::bullet_detail
