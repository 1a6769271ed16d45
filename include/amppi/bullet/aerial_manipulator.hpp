// The aerial manipulator as a Bullet rigid body: the platform's collision cylinder, the rigid
// rod along +x_B and the hook pointing down at its end (paper §V, reference.md), with Table I
// mass and inertia set explicitly (the rod and hook are massless, the COM is the body origin).
#pragma once

#include <cmath>
#include <memory>

#include <Eigen/Core>

#include "amppi/bullet/detail/physics.hpp"
#include "amppi/control/detail/validation.hpp"
#include "amppi/control/rigid_body.hpp"

namespace amppi {

/// Collision geometry of the AM in F_B. The hook tip, the end-effector point r_EE of eq. (19),
/// is at (rod_length, 0, -hook_length).
struct AerialManipulatorGeometry {
  double body_radius = 0.2;   ///< platform collision cylinder radius [m] (axis z_B)
  double body_height = 0.3;   ///< platform collision cylinder height [m], centred on O_B
  double rod_length = 0.6;    ///< horizontal distance from O_B to the hook axis [m]
  double hook_length = 0.05;  ///< hook length below the rod axis [m]
  double rod_radius = 0.0075; ///< radius of the rod and of the hook [m]

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "AerialManipulatorGeometry";
    detail::require_size(owner, "body_radius", body_radius);
    detail::require_size(owner, "body_height", body_height);
    detail::require_size(owner, "rod_length", rod_length);
    detail::require_size(owner, "hook_length", hook_length);
    detail::require_size(owner, "rod_radius", rod_radius);
    if (!(rod_length > body_radius + 2.0 * rod_radius)) {
      detail::fail_parameter(owner, "rod_length", detail::to_text(rod_length),
                             "greater than body_radius + 2 rod_radius = " +
                                 detail::to_text(body_radius + 2.0 * rod_radius) +
                                 ", so that the hook is outside the platform");
    }
    if (!(2.0 * rod_radius < body_height)) {
      detail::fail_parameter(owner, "rod_radius", detail::to_text(rod_radius),
                             "less than body_height / 2");
    }
  }

  /// r_EE in F_B: the centre of the hook's lower end.
  Eigen::Vector3d end_effector() const { return {rod_length, 0.0, -hook_length}; }
};

namespace bullet_detail {

/// Child indices of the AM's compound shape (contact points report them).
enum ManipulatorPart : int { kPlatform = 0, kRod = 1, kHook = 2 };

/// The AM body: compound shape (platform cylinder, rod capsule, hook capsule) and rigid body.
class ManipulatorBody {
 public:
  ManipulatorBody(const AerialManipulatorGeometry& g, const RigidBodyParams& body)
      : platform_(btVector3(g.body_radius, g.body_radius, 0.5 * g.body_height)),
        rod_(g.rod_radius, g.rod_length - g.rod_radius - g.body_radius),
        hook_(g.rod_radius, g.hook_length) {
    btTransform t = btTransform::getIdentity();
    shape_.addChildShape(t, &platform_);  // kPlatform
    // kRod: from the platform's rim to one rod radius short of the hook's axis, so that what
    // touches the handle or a spoke ahead of the rod's end is the hook.
    t.setOrigin(btVector3(0.5 * (g.rod_length - g.rod_radius + g.body_radius), 0.0, 0.0));
    shape_.addChildShape(t, &rod_);
    t.setOrigin(btVector3(g.rod_length, 0.0, -0.5 * g.hook_length));
    shape_.addChildShape(t, &hook_);  // kHook
    const btVector3 inertia(body.inertia_diagonal.x(), body.inertia_diagonal.y(),
                            body.inertia_diagonal.z());
    btRigidBody::btRigidBodyConstructionInfo info(body.mass, nullptr, &shape_, inertia);
    info.m_friction = 1.0;  // the combined friction is the product: the object's value decides
    info.m_restitution = 0.0;
    info.m_linearSleepingThreshold = 0.0;
    info.m_angularSleepingThreshold = 0.0;
    body_ = std::make_unique<btRigidBody>(info);
    body_->setUserIndex(kManipulator);
    body_->forceActivationState(DISABLE_DEACTIVATION);
  }
  ManipulatorBody(const ManipulatorBody&) = delete;
  ManipulatorBody& operator=(const ManipulatorBody&) = delete;

  btRigidBody& body() { return *body_; }
  const btRigidBody& body() const { return *body_; }

  /// Puts the body at x exactly, with no force and no history.
  void set_state(const RigidBodyState& x) {
    const btTransform pose = to_bt(x.attitude, x.position);
    body_->setWorldTransform(pose);
    body_->setInterpolationWorldTransform(pose);
    const btVector3 v = to_bt(x.attitude * x.linear_velocity);
    const btVector3 w = to_bt(x.attitude * x.angular_velocity);
    body_->setLinearVelocity(v);
    body_->setAngularVelocity(w);
    body_->setInterpolationLinearVelocity(v);
    body_->setInterpolationAngularVelocity(w);
    body_->clearForces();
    body_->setHitFraction(1.0);
    body_->forceActivationState(DISABLE_DEACTIVATION);
    body_->setDeactivationTime(0.0);
    body_->updateInertiaTensor();
  }

  /// The body as it is now, for restore(); Bullet computed its world inertia at its pose.
  void save(BodySnapshot& s) const {
    s.save(*body_);
    s.inertia_pose = s.pose;
  }
  /// Back to save(s)'s moment.
  void restore(const BodySnapshot& s) { s.restore(*body_); }

  /// Reads the body into x (velocities in F_B, as RigidBodyState has them).
  void get_state(RigidBodyState& x) const {
    const btTransform& pose = body_->getWorldTransform();
    x.position = to_eigen(pose.getOrigin());
    x.attitude = to_eigen(pose.getBasis());
    x.linear_velocity = x.attitude.transpose() * to_eigen(body_->getLinearVelocity());
    x.angular_velocity = x.attitude.transpose() * to_eigen(body_->getAngularVelocity());
  }

 private:
  btCylinderShapeZ platform_;
  btCapsuleShapeX rod_;
  btCapsuleShapeZ hook_;
  btCompoundShape shape_{true, 3};
  std::unique_ptr<btRigidBody> body_;
};

}  // namespace bullet_detail
}  // namespace amppi
