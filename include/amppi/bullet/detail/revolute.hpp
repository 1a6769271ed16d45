// A body turning about a fixed vertical axis (the door's hinge, the valve's shaft), made exact:
// the body's origin sits on the axis and Bullet's linear and angular factors lock every motion
// but the turn about z_W, so there is no joint drift and no joint to solve. What remains of the
// joint, Coulomb friction and the angle limits, is a constraint of at most three rows about the
// axis (AxisRows); viscous damping is a torque. Not API.
//
// Why not btHingeConstraint or btMultiBody: a hinge constraint is five stiff rows solved every
// step, drifts by its ERP under load, and was a quarter of a contact step's time here; a
// btMultiBody needs its own world type and solver. A body with factors is plain rigid-body
// state, which also keeps reset() exact. The price: the axis must be a world axis (z_W), which
// the paper's door and valve are.
#pragma once

#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "amppi/bullet/detail/physics.hpp"
#include "amppi/control/detail/validation.hpp"

namespace amppi::bullet_detail {

inline void require_non_negative(const std::string& owner, const std::string& field, double v) {
  if (!(std::isfinite(v) && v >= 0.0)) {
    detail::fail_parameter(owner, field, detail::to_text(v), "finite and >= 0");
  }
}

/// R_z(heading): the frame of an object turned by `heading` about z_W, built so that its third
/// row and column are exactly (0, 0, 1).
inline Eigen::Matrix3d heading_rotation(double heading) {
  const double c = std::cos(heading), s = std::sin(heading);
  Eigen::Matrix3d r;
  r << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
  return r;
}

/// The joint rows about z_W between a turning body and a static anchor: Coulomb friction (one
/// row, target rate 0, impulse bounded by friction * h) and, where a limit can be reached within
/// the step, one unilateral row per limit. A limit row lets the body reach the limit exactly at
/// the end of the step (a speculative limit: no overshoot, no bounce) and pushes back with
/// Baumgarte factor erp when it is past it.
class AxisRows final : public btTypedConstraint {
 public:
  AxisRows(btRigidBody& body, btRigidBody& anchor, double friction, double lower, double upper)
      : btTypedConstraint(MAX_CONSTRAINT_TYPE, body, anchor),
        friction_(friction),
        lower_(lower),
        upper_(upper) {}

  /// What the coming step starts from: joint angle, rate and step length.
  void prepare(double angle, double rate, double h) {
    angle_ = angle;
    rate_ = rate;
    h_ = h;
  }

  void getInfo1(btConstraintInfo1* info) override {
    const double reach = std::abs(rate_) * h_ + 1e-3;
    friction_row_ = friction_ > 0.0;
    lower_row_ = angle_ - lower_ < reach;
    upper_row_ = upper_ - angle_ < reach;
    info->m_numConstraintRows = int(friction_row_) + int(lower_row_) + int(upper_row_);
    info->nub = 0;
  }

  void getInfo2(btConstraintInfo2* info) override {
    const int skip = info->rowskip;
    int row = 0;
    const auto axis_row = [&](double target_rate, double lo, double hi) {
      const int i = row * skip;
      info->m_J1angularAxis[i + 2] = 1.0;
      info->m_J2angularAxis[i + 2] = -1.0;
      info->m_constraintError[i] = target_rate;
      info->m_lowerLimit[i] = lo;
      info->m_upperLimit[i] = hi;
      if (info->cfm) info->cfm[i] = 0.0;
      ++row;
    };
    const double inf = std::numeric_limits<double>::infinity();
    const double fps = info->fps;
    const double erp = info->erp;
    if (friction_row_) axis_row(0.0, -friction_ * h_, friction_ * h_);
    if (lower_row_) {
      const double gap = lower_ - angle_;  // > 0: past the limit
      axis_row(gap * fps * (gap > 0.0 ? erp : 1.0), 0.0, inf);
    }
    if (upper_row_) {
      const double gap = upper_ - angle_;  // < 0: past the limit
      axis_row(gap * fps * (gap < 0.0 ? erp : 1.0), -inf, 0.0);
    }
  }

  void setParam(int /*num*/, btScalar /*value*/, int /*axis*/) override {}
  btScalar getParam(int /*num*/, int /*axis*/) const override { return 0.0; }

 private:
  double friction_, lower_, upper_;
  double angle_ = 0.0, rate_ = 0.0, h_ = 0.0;
  bool friction_row_ = false, lower_row_ = false, upper_row_ = false;
};

/// Turns `body` into a body that can only turn about the vertical axis through `origin`, with
/// moment of inertia `axis_inertia` about it. The body's frame has the axes of R_z(heading) at
/// joint angle 0 and its origin at `origin`; its shapes are placed in that frame.
class RevoluteJoint final : public SelfIntegrated {
 public:
  /// A mass large enough that its inverse vanishes in Bullet's contact denominators (which use
  /// 1/m without the linear factor); it has no other effect, since the body feels no force.
  static constexpr double kLockedMass = 1e12;

  RevoluteJoint(btRigidBody& body, const Eigen::Vector3d& origin, double heading,
                double axis_inertia, double friction, double damping,
                double lower = -std::numeric_limits<double>::infinity(),
                double upper = std::numeric_limits<double>::infinity())
      : body_(body),
        origin_(origin),
        frame_(heading_rotation(heading)),
        damping_(damping),
        anchor_(btRigidBody::btRigidBodyConstructionInfo(0.0, nullptr, nullptr)),
        rows_(body, anchor_, friction, lower, upper) {
    body_.setMassProps(kLockedMass, btVector3(axis_inertia, axis_inertia, axis_inertia));
    body_.setLinearFactor(btVector3(0.0, 0.0, 0.0));
    body_.setAngularFactor(btVector3(0.0, 0.0, 1.0));
    // No gravity (its torque about a vertical axis is zero) and no gyroscopic term (the rate is
    // along a principal axis): nothing bypasses the factors.
    body_.setFlags(BT_DISABLE_WORLD_GRAVITY);
    body_.setGravity(btVector3(0.0, 0.0, 0.0));
    anchor_.setWorldTransform(to_bt(frame_, origin_));
  }
  RevoluteJoint(const RevoluteJoint&) = delete;
  RevoluteJoint& operator=(const RevoluteJoint&) = delete;

  btTypedConstraint& constraint() { return rows_; }
  Eigen::Vector3d axis() const { return Eigen::Vector3d::UnitZ(); }
  const Eigen::Vector3d& origin() const { return origin_; }
  const Eigen::Matrix3d& frame() const { return frame_; }

  /// Puts the body at joint angle `angle` turning at `rate`, with no force and no history.
  void set_state(double angle, double rate) {
    angle_ = angle;
    const btTransform pose = pose_at(angle);
    body_.setWorldTransform(pose);
    body_.setInterpolationWorldTransform(pose);
    const btVector3 w(0.0, 0.0, rate);
    body_.setLinearVelocity(btVector3(0.0, 0.0, 0.0));
    body_.setAngularVelocity(w);
    body_.setInterpolationLinearVelocity(btVector3(0.0, 0.0, 0.0));
    body_.setInterpolationAngularVelocity(w);
    body_.clearForces();
    body_.setHitFraction(1.0);
    body_.forceActivationState(DISABLE_DEACTIVATION);
    body_.setDeactivationTime(0.0);
    body_.updateInertiaTensor();
  }

  /// Joint angle (continuous: it counts turns) and rate about z_W.
  double angle() const { return angle_; }
  double rate() const { return body_.getAngularVelocity().z(); }

  /// Before a step of h: the friction and limit rows' inputs and the damping torque.
  void before_substep(double h) {
    const double w = rate();
    rows_.prepare(angle_, w, h);
    if (damping_ > 0.0) body_.applyTorque(btVector3(0.0, 0.0, -damping_ * w));
  }

  /// The turn over a step of h at the rate the solver left: exact for a fixed axis. (The world
  /// inertia needs no update: the inertia is isotropic.)
  void integrate(btScalar h) override {
    angle_ += rate() * h;
    body_.setWorldTransform(pose_at(angle_));
  }

 private:
  btTransform pose_at(double angle) const {
    return to_bt(frame_ * heading_rotation(angle), origin_);
  }

  btRigidBody& body_;
  double angle_ = 0.0;
  Eigen::Vector3d origin_;
  Eigen::Matrix3d frame_;
  double damping_;
  btRigidBody anchor_;  // static, never added to the world: the joint's fixed side
  AxisRows rows_;
};

}  // namespace amppi::bullet_detail
