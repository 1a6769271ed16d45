// Narrowphase between two compound shapes (the AM against the door or the valve), replacing
// btCompoundCompoundCollisionAlgorithm. Not API.
//
// Bullet's algorithm keeps its child pairs in a hash map and frees a child pair, and the
// scratch array it queued it in, whenever the children's boxes part: a rollout that makes and
// breaks contact allocates inside step(). Here every child pair has a fixed slot; its algorithm
// (from the dispatcher's pool) is made on the first overlap and kept, and when the boxes part
// its contacts are dropped, which is what freeing it did. With a handful of children a double
// loop over child boxes also costs less than the trees and the hash lookups.
#pragma once

#include <new>
#include <vector>

#include <btBulletCollisionCommon.h>

namespace amppi::bullet_detail {

class CompoundPairAlgorithm final : public btCollisionAlgorithm {
 public:
  CompoundPairAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                        const btCollisionObjectWrapper* a, const btCollisionObjectWrapper* b)
      : btCollisionAlgorithm(ci),
        count0_(compound(a).getNumChildShapes()),
        count1_(compound(b).getNumChildShapes()) {
    slots_.resize(count0_ * count1_, nullptr);
    may_have_contacts_.resize(count0_ * count1_, false);
    // Compound a's children in its own frame: fixed.
    const btCompoundShape& shape0 = compound(a);
    min0_.resize(count0_, btVector3(0.0, 0.0, 0.0));
    max0_.resize(count0_, btVector3(0.0, 0.0, 0.0));
    for (int i = 0; i < count0_; ++i) {
      shape0.getChildShape(i)->getAabb(shape0.getChildTransform(i), min0_[i], max0_[i]);
      if (i == 0) {
        all_min0_ = min0_[i];
        all_max0_ = max0_[i];
      }
      all_min0_.setMin(min0_[i]);
      all_max0_.setMax(max0_[i]);
    }
    min1_.resize(count1_, btVector3(0.0, 0.0, 0.0));
    max1_.resize(count1_, btVector3(0.0, 0.0, 0.0));
    near1_.resize(count1_, false);
    world1_.resize(count1_, btTransform::getIdentity());
    world1_known_.resize(count1_, false);
    scratch_.reserve(4);
  }
  CompoundPairAlgorithm(const CompoundPairAlgorithm&) = delete;
  CompoundPairAlgorithm& operator=(const CompoundPairAlgorithm&) = delete;
  ~CompoundPairAlgorithm() override {
    for (int i = 0; i < slots_.size(); ++i) {
      if (slots_[i]) {
        slots_[i]->~btCollisionAlgorithm();
        m_dispatcher->freeCollisionAlgorithm(slots_[i]);
      }
    }
  }

  /// Child boxes are compared in the frame of compound a, so which child pairs are tested (and
  /// hence which speculative contacts exist) depends only on the two bodies' relative pose, not
  /// on where the scene sits in the world. A child's world transform is computed once per call,
  /// when a first pair needs it, and a child pair that has not been processed since its contacts
  /// were last dropped is not visited again when its boxes part (its manifold is empty).
  void processCollision(const btCollisionObjectWrapper* a, const btCollisionObjectWrapper* b,
                        const btDispatcherInfo& info, btManifoldResult* out) override {
    const btCompoundShape& shape0 = compound(a);
    const btCompoundShape& shape1 = compound(b);
    const btTransform& world0 = a->getWorldTransform();
    const btTransform& world1 = b->getWorldTransform();
    const btTransform b_in_a = world0.inverseTimes(world1);
    for (int j = 0; j < count1_; ++j) {
      shape1.getChildShape(j)->getAabb(b_in_a * shape1.getChildTransform(j), min1_[j], max1_[j]);
      near1_[j] = TestAabbAgainstAabb2(all_min0_, all_max0_, min1_[j], max1_[j]);
      world1_known_[j] = false;
    }
    const btCollisionObjectWrapper* saved0 = out->getBody0Wrap();
    const btCollisionObjectWrapper* saved1 = out->getBody1Wrap();
    for (int i = 0; i < count0_; ++i) {
      btTransform t0;
      bool t0_known = false;
      for (int j = 0; j < count1_; ++j) {
        const int s = i * count1_ + j;
        if (!near1_[j] || !TestAabbAgainstAabb2(min0_[i], max0_[i], min1_[j], max1_[j])) {
          if (may_have_contacts_[s]) {
            drop_contacts(*slots_[s]);
            may_have_contacts_[s] = false;
          }
          continue;
        }
        if (!t0_known) {
          t0 = world0 * shape0.getChildTransform(i);
          t0_known = true;
        }
        if (!world1_known_[j]) {
          world1_[j] = world1 * shape1.getChildTransform(j);
          world1_known_[j] = true;
        }
        const btCollisionObjectWrapper child0(a, shape0.getChildShape(i), a->getCollisionObject(),
                                              t0, -1, i);
        const btCollisionObjectWrapper child1(b, shape1.getChildShape(j), b->getCollisionObject(),
                                              world1_[j], -1, j);
        btCollisionAlgorithm*& slot = slots_[s];
        if (!slot) {
          slot = m_dispatcher->findAlgorithm(&child0, &child1, nullptr, BT_CONTACT_POINT_ALGORITHMS);
        }
        out->setBody0Wrap(&child0);
        out->setBody1Wrap(&child1);
        out->setShapeIdentifiersA(-1, i);
        out->setShapeIdentifiersB(-1, j);
        slot->processCollision(&child0, &child1, info, out);
        may_have_contacts_[s] = true;
      }
    }
    out->setBody0Wrap(saved0);
    out->setBody1Wrap(saved1);
  }

  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1.0;  // no continuous collision detection
  }

  void getAllContactManifolds(btManifoldArray& manifolds) override {
    for (int i = 0; i < slots_.size(); ++i) {
      if (slots_[i]) slots_[i]->getAllContactManifolds(manifolds);
    }
  }

  /// The cached contact points of every child pair (their warm start included).
  struct Contacts {
    std::vector<int> counts;               // per child pair
    std::vector<btManifoldPoint> points;   // 4 per child pair, the first counts[s] in use
  };

  /// Copies every child pair's contact points into c (allocating only the first time); returns
  /// how many points there are.
  int save(Contacts& c) const {
    const int pairs = slots_.size();
    c.counts.assign(static_cast<std::size_t>(pairs), 0);
    c.points.resize(static_cast<std::size_t>(pairs) * MANIFOLD_CACHE_SIZE);
    int total = 0;
    for (int s = 0; s < pairs; ++s) {
      const btPersistentManifold* m = manifold(s);
      if (!m) continue;
      const int n = m->getNumContacts();
      for (int k = 0; k < n; ++k) {
        c.points[static_cast<std::size_t>(s * MANIFOLD_CACHE_SIZE + k)] = m->getContactPoint(k);
      }
      c.counts[static_cast<std::size_t>(s)] = n;
      total += n;
    }
    return total;
  }

  /// Puts back the points of save(c), which this algorithm wrote (a child pair that has no
  /// manifold yet had none then either: its algorithm is made at its first overlap and kept).
  void restore(const Contacts& c) {
    for (int s = 0; s < slots_.size(); ++s) {
      btPersistentManifold* m = manifold(s);
      if (!m) continue;
      const int n = c.counts[static_cast<std::size_t>(s)];
      m->clearManifold();
      m->setNumContacts(n);
      for (int k = 0; k < n; ++k) {
        m->getContactPoint(k) = c.points[static_cast<std::size_t>(s * MANIFOLD_CACHE_SIZE + k)];
      }
      may_have_contacts_[s] = n > 0;
    }
  }

  struct CreateFunc final : btCollisionAlgorithmCreateFunc {
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* a,
                                                   const btCollisionObjectWrapper* b) override {
      void* memory = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(CompoundPairAlgorithm));
      return new (memory) CompoundPairAlgorithm(ci, a, b);
    }
  };

 private:
  static const btCompoundShape& compound(const btCollisionObjectWrapper* w) {
    return *static_cast<const btCompoundShape*>(w->getCollisionShape());
  }

  /// Child pair s's manifold, or null if it has none yet (a convex pair algorithm makes its
  /// manifold at its first call and keeps it).
  btPersistentManifold* manifold(int s) const {
    if (!slots_[s]) return nullptr;
    scratch_.resize(0);
    slots_[s]->getAllContactManifolds(scratch_);
    return scratch_.size() > 0 ? scratch_[0] : nullptr;
  }

  void drop_contacts(btCollisionAlgorithm& algorithm) {
    scratch_.resize(0);
    algorithm.getAllContactManifolds(scratch_);
    for (int k = 0; k < scratch_.size(); ++k) {
      if (scratch_[k]->getNumContacts() > 0) scratch_[k]->clearManifold();
    }
  }

  int count0_, count1_;
  btAlignedObjectArray<btCollisionAlgorithm*> slots_;
  btAlignedObjectArray<btVector3> min0_, max0_, min1_, max1_;  // child boxes in a's frame
  btVector3 all_min0_{0.0, 0.0, 0.0}, all_max0_{0.0, 0.0, 0.0};  // all of a's children
  btAlignedObjectArray<bool> near1_;                             // b's child meets that box
  btAlignedObjectArray<btTransform> world1_;                     // b's children in the world
  btAlignedObjectArray<bool> world1_known_;                      // world1_[j] is this call's
  // Whether the child pair's manifold may hold points: set when the pair is processed, cleared
  // when its contacts are dropped (Bullet adds points to a manifold only in processCollision).
  btAlignedObjectArray<bool> may_have_contacts_;
  mutable btManifoldArray scratch_;
};

}  // namespace amppi::bullet_detail
