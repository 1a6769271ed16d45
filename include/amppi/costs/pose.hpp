// The pose cost of eq. (17): weighted squared position error and squared SO(3)-log attitude error
// of the AM against a goal pose q*, written once over the scalar type (double, or Lanes<W> for
// FreeFlightCost's batched stage).
#pragma once

#include <Eigen/Core>
#include <string_view>

#include "amppi/control/rigid_body.hpp"
#include "amppi/lie/small_geometry.hpp"
#include "amppi/lie/so3.hpp"

namespace amppi {

/// c_q = (q - q*)^T Q_q (q - q*) of eq. (17), Q_q = blkdiag(Q_pos I_3, Q_att I_3), where the
/// attitude difference is the rotation vector Log(R*^T R_B), so c_q = Q_pos |r - r*|^2 +
/// Q_att angle(R*, R_B)^2 (angle in [0, pi]). Defaults: Table II, free flight.
///
/// A term for TermCost: it evaluates a RigidBodyState, or any state with a `body` member that is
/// one (FreeFlightState and the Bullet models' states).
struct PoseCost {
  static constexpr std::string_view name = "pose";  ///< Its name in a TermCost.

  Eigen::Vector3d goal_position = Eigen::Vector3d::Zero();      ///< r*, in F_W
  Eigen::Matrix3d goal_attitude = Eigen::Matrix3d::Identity();  ///< R*, body to world
  double position_weight = 20.0;                                ///< Q_pos
  double attitude_weight = 10.0;                                ///< Q_att

  /// Q_pos |r - r*|^2, the squares summed (x + y) + z; r of double or of Lanes<W> (each lane
  /// the double's result).
  template <GeometryScalar T>
  AMPPI_LANES_INLINE T position_term(const Vec3<T>& r) const {
    return position_weight * squared_norm(r - vec3(goal_position));
  }
  /// Q_pos |r - r*|^2 for an Eigen vector.
  double position_term(const Eigen::Vector3d& r) const { return position_term(vec3(r)); }
  /// Q_att |Log(R*^T R_B)|^2; R_B of double or of Lanes<W>.
  template <GeometryScalar T>
  AMPPI_LANES_INLINE T attitude_term(const Mat3<T>& r_b) const {
    const T angle = so3::angle_between(mat3(goal_attitude), r_b);
    return attitude_weight * angle * angle;
  }
  /// Q_att |Log(R*^T R_B)|^2 for an Eigen matrix.
  double attitude_term(const Eigen::Matrix3d& r_b) const { return attitude_term(mat3(r_b)); }

  /// Eq. (17) for a pose of double or of Lanes<W>: the one implementation, which the overloads
  /// below run on doubles and FreeFlightCost's batched stage on lanes.
  template <GeometryScalar T>
  AMPPI_LANES_INLINE T value(const Vec3<T>& r, const Mat3<T>& r_b) const {
    return position_term(r) + attitude_term(r_b);
  }
  /// Eq. (17) for a pose (r in F_W, R_B body to world).
  double operator()(const Eigen::Vector3d& r, const Eigen::Matrix3d& r_b) const {
    return value(vec3(r), mat3(r_b));
  }
  /// Eq. (17) for the pose of x.
  double operator()(const RigidBodyState& x) const { return (*this)(x.position, x.attitude); }
  /// Eq. (17) for the pose of x.body.
  template <class State>
  requires requires(const State& s) {
    { s.body } -> std::convertible_to<const RigidBodyState&>;
  }
  double operator()(const State& x) const { return (*this)(x.body.position, x.body.attitude); }
};

}  // namespace amppi
