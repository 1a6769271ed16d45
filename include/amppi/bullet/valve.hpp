// The valve world (paper §V-B, reference.md): a hand wheel (the paper's: 0.24 m, three spokes;
// here any rim radius and 3-6 spokes) turning about a vertical axis, with friction; ValveWorld is the Model that rolls the
// impedance-controlled AM out against it.
#pragma once

#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include <Eigen/Core>

#include "amppi/bullet/detail/physics.hpp"
#include "amppi/bullet/detail/revolute.hpp"
#include "amppi/bullet/interaction_world.hpp"
#include "amppi/control/detail/validation.hpp"

namespace amppi {

/// Geometry, mass, placement and joint of the valve.
///
/// Valve frame V (`centre`, `heading`): origin at the hub centre, z_V = z_W the rotation axis,
/// x_V at `heading` from x_W; the rim's centre line is the circle of radius rim_radius in the
/// horizontal plane through V, spoke 0 points along x_V at o_v = 0, and o_v is the rotation about
/// +z_W, unbounded (it counts turns).
struct ValveParams {
  Eigen::Vector3d centre{0.0, 0.0, 1.0};  ///< V in F_W [m]
  double heading = 0.0;                   ///< angle from x_W to x_V about z_W [rad]
  double rim_radius = 0.11;          ///< rim centre line [m] (outer diameter 0.24 m)
  double rim_section_radius = 0.01;  ///< rim tube [m]
  int rim_segments = 16;             ///< capsules approximating the rim
  int spokes = 3;                    ///< spokes, evenly spaced, spoke 0 along x_V (3-6)
  double spoke_radius = 0.01;        ///< collision radius of the spokes [m]
  double hub_radius = 0.02;          ///< [m]
  double hub_height = 0.03;          ///< [m]
  double mass = 0.5;                 ///< [kg]; inertia of a ring of radius rim_radius
  double friction = 0.2;             ///< Coulomb friction torque of the joint [N m]
  double damping = 0.05;             ///< viscous damping of the joint [N m s/rad]

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "ValveParams";
    detail::require_placement(owner, "centre", centre);
    if (!std::isfinite(heading)) {
      detail::fail_parameter(owner, "heading", detail::to_text(heading), "finite");
    }
    detail::require_size(owner, "rim_radius", rim_radius);
    detail::require_size(owner, "rim_section_radius", rim_section_radius);
    detail::require_size(owner, "spoke_radius", spoke_radius);
    detail::require_size(owner, "hub_radius", hub_radius);
    detail::require_size(owner, "hub_height", hub_height);
    detail::require_mass(owner, "mass", mass);
    bullet_detail::require_non_negative(owner, "friction", friction);
    bullet_detail::require_non_negative(owner, "damping", damping);
    if (spokes < 3 || spokes > 6) {
      detail::fail_parameter(owner, "spokes", detail::to_text(spokes), "in [3, 6]");
    }
    if (rim_segments < 6 || rim_segments > 64) {
      detail::fail_parameter(owner, "rim_segments", detail::to_text(rim_segments),
                             "in [6, 64]");
    }
    if (!(hub_radius + rim_section_radius < rim_radius)) {
      detail::fail_parameter(owner, "hub_radius", detail::to_text(hub_radius),
                             "less than rim_radius - rim_section_radius = " +
                                 detail::to_text(rim_radius - rim_section_radius));
    }
  }
};

/// The hand wheel, turning about z_V (see bullet_detail::RevoluteJoint; no limit). Compound
/// children: 0 hub, 1 to `spokes` the spokes, then the rim's capsules. ValveWorld::object()
/// returns it, for the valve's geometry in F_W.
class ValveBody {
 public:
  using Params = ValveParams;  ///< Its parameters.

  /// Builds the shapes, the body and the joint from `p`, with `contact_friction` against the
  /// AM; the wheel at o_v = 0, at rest. `p` must be valid (ValveParams::validate).
  ValveBody(const ValveParams& p, double contact_friction)
      : p_(p),
        hub_(btVector3(p.hub_radius, p.hub_radius, 0.5 * p.hub_height)),
        spoke_(p.spoke_radius, p.rim_radius - p.hub_radius),
        rim_(p.rim_section_radius,
             2.0 * p.rim_radius * std::sin(std::numbers::pi / p.rim_segments)),
        shape_(true, 1 + p.spokes + p.rim_segments) {
    shape_.addChildShape(btTransform::getIdentity(), &hub_);
    for (int i = 0; i < p.spokes; ++i) {
      const double a = 2.0 * std::numbers::pi * i / p.spokes;
      const double r = 0.5 * (p.rim_radius + p.hub_radius);
      shape_.addChildShape(
          btTransform(btQuaternion(btVector3(0, 0, 1), a), btVector3(r * std::cos(a), r * std::sin(a), 0.0)),
          &spoke_);
    }
    const double chord_centre = p.rim_radius * std::cos(std::numbers::pi / p.rim_segments);
    for (int i = 0; i < p.rim_segments; ++i) {
      const double a = 2.0 * std::numbers::pi * (i + 0.5) / p.rim_segments;
      shape_.addChildShape(btTransform(btQuaternion(btVector3(0, 0, 1), a + 0.5 * std::numbers::pi),
                                       btVector3(chord_centre * std::cos(a),
                                                 chord_centre * std::sin(a), 0.0)),
                           &rim_);
    }
    btRigidBody::btRigidBodyConstructionInfo info(1.0, nullptr, &shape_);
    info.m_friction = contact_friction;
    info.m_restitution = 0.0;
    info.m_linearSleepingThreshold = 0.0;
    info.m_angularSleepingThreshold = 0.0;
    body_ = std::make_unique<btRigidBody>(info);
    body_->setUserIndex(bullet_detail::kObject);
    body_->forceActivationState(DISABLE_DEACTIVATION);
    // A ring of radius rim_radius about its axis.
    joint_ = std::make_unique<bullet_detail::RevoluteJoint>(*body_, p.centre, p.heading,
                                             p.mass * p.rim_radius * p.rim_radius, p.friction,
                                             p.damping);
    set_state(0.0, 0.0);
  }
  ValveBody(const ValveBody&) = delete;
  ValveBody& operator=(const ValveBody&) = delete;

  /// The parameters it was built from.
  const ValveParams& params() const { return p_; }
  /// Its Bullet body (the world adds it; its transform is the object's frame turned by o).
  btRigidBody& body() { return *body_; }
  /// Its Bullet body.
  const btRigidBody& body() const { return *body_; }
  /// The joint's constraint rows (friction, limits), which the world adds.
  btTypedConstraint& joint() { return joint_->constraint(); }

  /// Puts the wheel at o_v = `angle` [rad] turning at `rate` [rad/s].
  void set_state(double angle, double rate) { joint_->set_state(angle, rate); }
  /// Before each Bullet step of h (the joint's damping torque).
  void before_substep(double h) { joint_->before_substep(h); }
  /// The joint, as the physics steps it.
  bullet_detail::ObjectJoint& integrator() { return *joint_; }
  /// The valve's joint, as the physics steps it.
  const bullet_detail::ObjectJoint& integrator() const { return *joint_; }
  /// o_v [rad], counting turns.
  double angle() const { return joint_->angle(); }
  /// d o_v / dt [rad/s].
  double rate() const { return joint_->rate(); }

  /// The rotation axis z_V, F_W.
  Eigen::Vector3d normal() const { return joint_->axis(); }
  /// The hub's centre V, F_W.
  Eigen::Vector3d centre() const { return joint_->origin(); }

  /// d p / d o_v for a point p that turns with the wheel, F_W [m/rad].
  Eigen::Vector3d motion_at(const Eigen::Vector3d& point) const {
    return joint_->axis().cross(point - centre());
  }

  /// The point of the rim's centre line closest to p (r_o of eq. 19).
  Eigen::Vector3d closest_point(const Eigen::Vector3d& point) const {
    const Eigen::Vector3d& a = joint_->axis();
    Eigen::Vector3d radial = point - centre();
    radial -= radial.dot(a) * a;
    const double norm = radial.norm();
    if (!(norm > 1e-12)) return centre() + p_.rim_radius * joint_->frame().col(0);
    return centre() + (p_.rim_radius / norm) * radial;
  }

  /// A level pose beside the wheel: rod along +x_V towards the axis, the hook tip `distance`
  /// outside the rim and 5 cm above the valve plane.
  void hover_pose(const AerialManipulatorGeometry& g, double distance, Eigen::Vector3d& position,
                  Eigen::Matrix3d& attitude) const {
    const Eigen::Vector3d x = joint_->frame().col(0);
    const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
    attitude.col(0) = x;
    attitude.col(1) = z.cross(x);
    attitude.col(2) = z;
    const Eigen::Vector3d tip =
        centre() - (p_.rim_radius + p_.rim_section_radius + distance) * x + 0.05 * z;
    position = tip - g.rod_length * x + g.hook_length * z;
  }

 private:
  ValveParams p_;
  btCylinderShapeZ hub_;
  btCapsuleShapeX spoke_;
  btCapsuleShapeX rim_;
  btCompoundShape shape_;
  std::unique_ptr<btRigidBody> body_;
  std::unique_ptr<bullet_detail::RevoluteJoint> joint_;
};

/// The valve world as an amppi Model (see InteractionWorld).
using ValveWorld = InteractionWorld<ValveBody>;
using ValveWorldParams = ValveWorld::Params;  ///< The parameters of a ValveWorld.

}  // namespace amppi
