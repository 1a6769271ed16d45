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
/// row, target rate 0, impulse bounded by friction * h) while the body is in contact (alone, the
/// joint applies friction itself: the same clamp, without a solver), and, where a limit can be
/// reached within the step, one unilateral row per limit. A limit row lets the body reach the
/// limit exactly at the end of the step (a speculative limit: no overshoot, no bounce) and
/// pushes back with Baumgarte factor erp when it is past it.
class AxisRows final : public btTypedConstraint {
 public:
  AxisRows(btRigidBody& body, btRigidBody& anchor, double friction, double lower, double upper)
      : btTypedConstraint(MAX_CONSTRAINT_TYPE, body, anchor),
        friction_(friction),
        lower_(lower),
        upper_(upper) {}

  /// What the coming step starts from: joint angle, rate and step length, and whether the body
  /// is in contact. Returns the number of rows.
  int prepare(double angle, double rate, double h, bool in_contact) {
    angle_ = angle;
    h_ = h;
    friction_row_ = friction_ > 0.0 && in_contact;
    if (in_contact) {
      // A contact can push it anywhere within the step: a limit row wherever one is in reach.
      const double reach = std::abs(rate) * h + 1e-3;
      lower_row_ = angle - lower_ < reach;
      upper_row_ = upper_ - angle < reach;
    } else {
      // Alone it only coasts (damping and friction slow it): a row where it would pass a limit.
      const double next = angle + rate * h;
      lower_row_ = next < lower_;
      upper_row_ = next > upper_;
    }
    return int(friction_row_) + int(lower_row_) + int(upper_row_);
  }
  bool friction_row() const { return friction_row_; }

  void getInfo1(btConstraintInfo1* info) override {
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
  double angle_ = 0.0, h_ = 0.0;
  bool friction_row_ = false, lower_row_ = false, upper_row_ = false;
};

/// Turns `body` into a body that can only turn about the vertical axis through `origin`, with
/// moment of inertia `axis_inertia` about it. The body's frame has the axes of R_z(heading) at
/// joint angle 0 and its origin at `origin`; its shapes are placed in that frame.
class RevoluteJoint final : public ObjectJoint {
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
        friction_(friction),
        inverse_inertia_(1.0 / axis_inertia),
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
    inertia_pose_ = pose;
  }

  void save(BodySnapshot& s) const override {
    s.save(body_);
    s.inertia_pose = inertia_pose_;
    s.joint_angle = angle_;
  }
  void restore(const BodySnapshot& s) override {
    s.restore(body_);
    inertia_pose_ = s.inertia_pose;
    angle_ = s.joint_angle;
  }

  /// Joint angle (continuous: it counts turns) and rate about z_W.
  double angle() const { return angle_; }
  double rate() const { return body_.getAngularVelocity().z(); }

  /// Before a step of h: the damping torque from the current rate.
  void before_substep(double h) {
    h_ = h;
    rate_before_ = rate();
    if (damping_ > 0.0) body_.applyTorque(btVector3(0.0, 0.0, -damping_ * rate_before_));
  }

  int prepare_rows(bool in_contact) override {
    return rows_.prepare(angle_, rate_before_, h_, in_contact);
  }

  /// Friction if the solver did not apply it (the body touched nothing: the row's clamp, done
  /// here), then the turn over h at the resulting rate, exact for a fixed axis. (The world
  /// inertia needs no update: the inertia is isotropic.)
  void integrate(btScalar h) override {
    if (friction_ > 0.0 && !rows_.friction_row()) {
      const double w = rate();
      const double stop = friction_ * h * inverse_inertia_;
      const double after = std::abs(w) <= stop ? 0.0 : w - std::copysign(stop, w);
      body_.setAngularVelocity(btVector3(0.0, 0.0, after));
    }
    angle_ += rate() * h;
    body_.setWorldTransform(pose_at(angle_));
  }

 private:
  btTransform pose_at(double angle) const {
    return to_bt(frame_ * heading_rotation(angle), origin_);
  }

  btRigidBody& body_;
  double angle_ = 0.0;
  // Where set_state computed the world inertia: integrate() turns the body without updating it
  // (it is isotropic, so only rounding would change).
  btTransform inertia_pose_ = btTransform::getIdentity();
  Eigen::Vector3d origin_;
  Eigen::Matrix3d frame_;
  double friction_;
  double inverse_inertia_;
  double damping_;
  double h_ = 0.0;
  double rate_before_ = 0.0;
  btRigidBody anchor_;  // static, never added to the world: the joint's fixed side
  AxisRows rows_;
};

}  // namespace amppi::bullet_detail
