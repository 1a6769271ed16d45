// The door world (paper §V-A, reference.md): a hinged door with a vertical bar handle standing
// off its panel near the free edge, hinged on either side, with an opening range, hinge friction
// and damping; DoorWorld is the Model that rolls the impedance-controlled AM out against it.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "amppi/bullet/detail/physics.hpp"
#include "amppi/bullet/detail/revolute.hpp"
#include "amppi/bullet/interaction_world.hpp"
#include "amppi/control/detail/validation.hpp"

namespace amppi {

/// Geometry, mass, placement and hinge of the door.
///
/// Door frame O (`hinge_position`, `heading`): origin on the hinge axis at the panel's lower
/// edge, z_O = z_W the hinge axis, x_O at `heading` from x_W about z_W, y_O = z_O x x_O the
/// normal of the panel's handle side, which faces the AM. Hinged on the right as the AM sees it
/// (HingeSide::right, the paper's door), the closed panel runs from the hinge along +x_O to its
/// free edge, and o_d is the rotation about +z_W; hinged on the left it is the mirror image: the
/// panel runs along -x_O and o_d is the rotation about -z_W. Either way the door opens towards
/// +y_O (it is pulled), o_d from 0 (closed) to max_angle (open).
struct DoorParams {
  /// Which side of the panel, as seen by the AM facing its handle side, the hinge is on.
  enum class HingeSide { right, left };
  Eigen::Vector3d hinge_position{0.0, 0.0, 0.5};  ///< O in F_W [m]
  double heading = 0.0;                           ///< angle from x_W to x_O about z_W [rad]
  HingeSide hinge_side = HingeSide::right;        ///< right: the paper's door
  double width = 0.36;       ///< panel, hinge to free edge [m]
  double height = 0.75;      ///< panel [m]
  double thickness = 0.018;  ///< panel [m]
  double mass = 3.0;         ///< panel (the handle is massless) [kg]
  double handle_length = 0.16;      ///< bar length, end to end of its axis [m]
  double handle_standoff = 0.057;   ///< bar axis to the panel's handle side [m]
  /// Bar end to its standoff's axis, at both ends [m]. With the standoffs at the very ends (0)
  /// a vertical hook cannot be directly behind the bar without rolling ~30 deg (the upper
  /// standoff is in its way); set in, the hook drops in behind the bar's top, above the upper
  /// standoff, as into a cabinet's bar pull (docs/tuning.md).
  double handle_leg_inset = 0.045;
  double handle_radius = 0.01;      ///< bar collision radius [m]
  double handle_leg_radius = 0.008; ///< standoff collision radius [m]
  double handle_edge_offset = 0.04; ///< bar axis to the free edge [m]
  double handle_height = 0.375;     ///< bar centre above the panel's lower edge [m]
  double max_angle = std::numbers::pi / 2;  ///< hinge upper limit [rad]
  double hinge_friction = 0.5;  ///< Coulomb friction torque of the hinge [N m]
  double hinge_damping = 0.5;   ///< viscous damping of the hinge [N m s/rad]
  /// What the world reports as r_o of eq. (19) (InteractionState::object_point).
  enum class DistanceReference {
    /// The closest point of the bar's axis, as the paper describes c_d.
    bar_axis,
    /// The closest point of the line through the middle of the gap between bar and panel, from
    /// the top of the upper standoff to `gap_reach` over the bar's top: where a hook that pulls
    /// the door must be. From the bar's axis, a hook hovering in front of the bar is as close as
    /// one behind it, and nothing draws a hook that slipped off back behind the bar.
    gap,
  };
  DistanceReference distance_reference = DistanceReference::bar_axis;  ///< r_o of eq. (19)
  double gap_reach = 0.02;  ///< the gap line's reach over the bar's top [m]

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "DoorParams";
    detail::require_placement(owner, "hinge_position", hinge_position);
    if (!std::isfinite(heading)) {
      detail::fail_parameter(owner, "heading", detail::to_text(heading), "finite");
    }
    detail::require_size(owner, "width", width);
    detail::require_size(owner, "height", height);
    detail::require_size(owner, "thickness", thickness);
    detail::require_mass(owner, "mass", mass);
    detail::require_size(owner, "handle_length", handle_length);
    detail::require_size(owner, "handle_standoff", handle_standoff);
    detail::require_size(owner, "handle_radius", handle_radius);
    detail::require_size(owner, "handle_leg_radius", handle_leg_radius);
    detail::require_size(owner, "handle_edge_offset", handle_edge_offset);
    detail::require_positive(owner, "max_angle", max_angle);
    bullet_detail::require_non_negative(owner, "gap_reach", gap_reach);
    bullet_detail::require_non_negative(owner, "hinge_friction", hinge_friction);
    bullet_detail::require_non_negative(owner, "hinge_damping", hinge_damping);
    if (!(handle_standoff > handle_radius)) {
      detail::fail_parameter(owner, "handle_standoff", detail::to_text(handle_standoff),
                             "greater than handle_radius = " + detail::to_text(handle_radius) +
                                 ", leaving a gap behind the bar");
    }
    if (!(handle_edge_offset < width)) {
      detail::fail_parameter(owner, "handle_edge_offset", detail::to_text(handle_edge_offset),
                             "less than width = " + detail::to_text(width));
    }
    if (!(handle_leg_inset >= 0.0 && handle_leg_inset < 0.5 * handle_length)) {
      detail::fail_parameter(owner, "handle_leg_inset", detail::to_text(handle_leg_inset),
                             "in [0, handle_length / 2 = " + detail::to_text(0.5 * handle_length) +
                                 ")");
    }
    const double half = 0.5 * handle_length + std::max(handle_radius, handle_leg_radius);
    if (!(handle_height - half >= 0.0 && handle_height + half <= height)) {
      detail::fail_parameter(owner, "handle_height", detail::to_text(handle_height),
                             "such that the handle lies on the panel, in [" +
                                 detail::to_text(half) + ", " + detail::to_text(height - half) +
                                 "]");
    }
    if (!(max_angle < std::numbers::pi)) {
      detail::fail_parameter(owner, "max_angle", detail::to_text(max_angle), "less than pi");
    }
    if (hinge_side != HingeSide::right && hinge_side != HingeSide::left) {
      detail::fail_parameter(owner, "hinge_side",
                             detail::to_text(static_cast<int>(hinge_side)), "right or left");
    }
  }

  /// +1 hinged on the right (the panel along +x_O, o_d about +z_W), -1 on the left.
  double side_sign() const { return hinge_side == HingeSide::left ? -1.0 : 1.0; }

  /// The bar's axis end points (lower, upper) in O for the closed door.
  Eigen::Vector3d handle_bottom_in_door_frame() const {
    return {side_sign() * (width - handle_edge_offset), 0.5 * thickness + handle_standoff,
            handle_height - 0.5 * handle_length};
  }
  /// The bar's upper axis end point in O for the closed door.
  Eigen::Vector3d handle_top_in_door_frame() const {
    return handle_bottom_in_door_frame() + Eigen::Vector3d(0.0, 0.0, handle_length);
  }
  /// The lower standoff's axis height above the panel's lower edge [m].
  double lower_leg_height() const { return handle_height - 0.5 * handle_length + handle_leg_inset; }
  /// The upper standoff's axis height above the panel's lower edge [m].
  double upper_leg_height() const { return handle_height + 0.5 * handle_length - handle_leg_inset; }
  /// The bar's axis to the middle of the gap between the bar's surface and the panel [m].
  double gap_offset() const { return 0.5 * (handle_standoff + handle_radius); }
  /// The gap line's lower end in O for the closed door (DistanceReference::gap).
  Eigen::Vector3d gap_bottom_in_door_frame() const {
    const Eigen::Vector3d top = handle_top_in_door_frame();
    return {top.x(), top.y() - gap_offset(), upper_leg_height() + handle_leg_radius};
  }
  /// The gap line's upper end in O for the closed door.
  Eigen::Vector3d gap_top_in_door_frame() const {
    const Eigen::Vector3d bottom = gap_bottom_in_door_frame();
    const double top = handle_top_in_door_frame().z() + gap_reach;
    return {bottom.x(), bottom.y(), std::max(top, bottom.z() + 1e-3)};
  }
};

/// The door panel with its handle, turning about its hinge (see bullet_detail::RevoluteJoint,
/// which turns it about +z_W by side_sign() o_d): the body's frame is O turned by that angle, so
/// its shapes are placed in O. DoorWorld::object() returns it, for the door's geometry in F_W.
class DoorBody {
 public:
  using Params = DoorParams;  ///< Its parameters.

  /// Builds the shapes, the body and the joint from `p`, with `contact_friction` against the
  /// AM; the door closed, at rest. `p` must be valid (DoorParams::validate).
  DoorBody(const DoorParams& p, double contact_friction)
      : p_(p),
        panel_(btVector3(0.5 * p.width, 0.5 * p.thickness, 0.5 * p.height)),
        bar_(p.handle_radius, p.handle_length),
        leg_(p.handle_leg_radius, p.handle_standoff),
        bar_bottom_(p.handle_bottom_in_door_frame()),
        bar_top_(p.handle_top_in_door_frame()),
        gap_bottom_(p.gap_bottom_in_door_frame()),
        gap_top_(p.gap_top_in_door_frame()) {
    btTransform t = btTransform::getIdentity();
    t.setOrigin(btVector3(p.side_sign() * 0.5 * p.width, 0.0, 0.5 * p.height));
    shape_.addChildShape(t, &panel_);  // kPanel
    t.setOrigin(bullet_detail::to_bt(0.5 * (bar_bottom_ + bar_top_)));
    shape_.addChildShape(t, &bar_);  // kHandleBar
    const double leg_y = 0.5 * p.thickness + 0.5 * p.handle_standoff;
    t.setOrigin(btVector3(bar_bottom_.x(), leg_y, p.lower_leg_height()));
    shape_.addChildShape(t, &leg_);  // kHandleLegLow
    t.setOrigin(btVector3(bar_top_.x(), leg_y, p.upper_leg_height()));
    shape_.addChildShape(t, &leg_);  // kHandleLegHigh

    btRigidBody::btRigidBodyConstructionInfo info(1.0, nullptr, &shape_);
    info.m_friction = contact_friction;
    info.m_restitution = 0.0;
    info.m_linearSleepingThreshold = 0.0;
    info.m_angularSleepingThreshold = 0.0;
    body_ = std::make_unique<btRigidBody>(info);
    body_->setUserIndex(bullet_detail::kObject);
    body_->forceActivationState(DISABLE_DEACTIVATION);
    // The panel about its edge: m (w^2 / 3 + d^2 / 12); the handle is massless.
    const double axis_inertia =
        p.mass * (p.width * p.width / 3.0 + p.thickness * p.thickness / 12.0);
    // The joint turns about +z_W: o_d in [0, max_angle] is side_sign() o_d for it.
    const double lower = p.hinge_side == DoorParams::HingeSide::left ? -p.max_angle : 0.0;
    const double upper = p.hinge_side == DoorParams::HingeSide::left ? 0.0 : p.max_angle;
    joint_ = std::make_unique<bullet_detail::RevoluteJoint>(
        *body_, p.hinge_position, p.heading, axis_inertia, p.hinge_friction, p.hinge_damping,
        lower, upper);
    set_state(0.0, 0.0);
  }
  DoorBody(const DoorBody&) = delete;
  DoorBody& operator=(const DoorBody&) = delete;

  /// The parameters it was built from.
  const DoorParams& params() const { return p_; }
  /// Its Bullet body (the world adds it; its transform is the object's frame turned by o).
  btRigidBody& body() { return *body_; }
  /// Its Bullet body.
  const btRigidBody& body() const { return *body_; }
  /// The joint's constraint rows (friction, limits), which the world adds.
  btTypedConstraint& joint() { return joint_->constraint(); }

  /// Puts the door at o_d = `angle` [rad] opening at `rate` [rad/s], at rest otherwise.
  void set_state(double angle, double rate) {
    joint_->set_state(p_.side_sign() * angle, p_.side_sign() * rate);
  }
  /// Before each Bullet step of h (the hinge's damping torque).
  void before_substep(double h) { joint_->before_substep(h); }
  /// The hinge, as the physics steps it.
  bullet_detail::ObjectJoint& integrator() { return *joint_; }
  /// The hinge, as the physics steps it.
  const bullet_detail::ObjectJoint& integrator() const { return *joint_; }
  /// o_d [rad]: 0 closed, max_angle open.
  double angle() const { return p_.side_sign() * joint_->angle(); }
  /// d o_d / dt [rad/s].
  double rate() const { return p_.side_sign() * joint_->rate(); }

  /// Unit normal of the panel's handle side, F_W.
  Eigen::Vector3d normal() const {
    const btMatrix3x3& b = body_->getWorldTransform().getBasis();
    return {b[0][1], b[1][1], b[2][1]};
  }

  /// The bar's axis end points in F_W (lower, upper), at the current door angle.
  Eigen::Vector3d handle_bottom() const { return world_point(bar_bottom_); }
  /// The bar's upper axis end point in F_W, at the current door angle.
  Eigen::Vector3d handle_top() const { return world_point(bar_top_); }

  /// r_o of eq. (19) for the point p: the closest point of the bar's axis or of the gap line
  /// (DoorParams::distance_reference).
  Eigen::Vector3d closest_point(const Eigen::Vector3d& point) const {
    if (p_.distance_reference == DoorParams::DistanceReference::bar_axis) {
      return closest_on_segment(handle_bottom(), handle_top(), point);
    }
    return closest_on_segment(world_point(gap_bottom_), world_point(gap_top_), point);
  }

  /// d p / d o_d for a point p that turns with the door, F_W [m/rad].
  Eigen::Vector3d motion_at(const Eigen::Vector3d& point) const {
    const Eigen::Vector3d axis(0.0, 0.0, p_.side_sign());
    return axis.cross(point - p_.hinge_position);
  }

  /// A level pose in front of the handle: rod along -normal, hook tip at the bar's centre
  /// height, `distance` in front of the bar's axis.
  void hover_pose(const AerialManipulatorGeometry& g, double distance, Eigen::Vector3d& position,
                  Eigen::Matrix3d& attitude) const {
    const Eigen::Vector3d x = -normal();
    const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
    attitude.col(0) = x;
    attitude.col(1) = z.cross(x);
    attitude.col(2) = z;
    const Eigen::Vector3d centre = 0.5 * (handle_bottom() + handle_top());
    position = centre - (distance + g.rod_length) * x + g.hook_length * z;
  }

 private:
  Eigen::Vector3d world_point(const Eigen::Vector3d& in_o) const {
    return bullet_detail::to_eigen(body_->getWorldTransform() * bullet_detail::to_bt(in_o));
  }
  static Eigen::Vector3d closest_on_segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                            const Eigen::Vector3d& point) {
    const Eigen::Vector3d ab = b - a;
    const double s = std::clamp((point - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return a + s * ab;
  }

  DoorParams p_;
  btBoxShape panel_;
  btCapsuleShapeZ bar_;
  btCapsuleShape leg_;  // along y
  btCompoundShape shape_{true, 4};
  Eigen::Vector3d bar_bottom_, bar_top_;  // in O
  Eigen::Vector3d gap_bottom_, gap_top_;  // in O, DistanceReference::gap
  std::unique_ptr<btRigidBody> body_;
  std::unique_ptr<bullet_detail::RevoluteJoint> joint_;
};

namespace bullet_detail {
/// Child indices of the door's compound shape.
enum DoorPart : int { kPanel = 0, kHandleBar = 1, kHandleLegLow = 2, kHandleLegHigh = 3 };
}  // namespace bullet_detail

/// The door world as an amppi Model (see InteractionWorld).
using DoorWorld = InteractionWorld<DoorBody>;
using DoorWorldParams = DoorWorld::Params;  ///< The parameters of a DoorWorld.

}  // namespace amppi
