// SE(3) pose error of eq. (9): position error and attitude error of a pose against its reference,
// both expressed in the body frame F_B.
#pragma once

#include <Eigen/Core>

#include "amppi/lie/so3.hpp"

namespace amppi::se3 {

/// q_e = [r_e; theta_e] of eq. (9): r_e = R_B^T (r - r_r) and theta_e = attitude_error(R_B,
/// R_{B,r}), with r, r_r in F_W and the attitudes body-to-world.
inline Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Vector3d& r, const Eigen::Matrix3d& r_b,
                                              const Eigen::Vector3d& r_ref,
                                              const Eigen::Matrix3d& r_b_ref) {
  Eigen::Matrix<double, 6, 1> q_e;
  q_e.head<3>() = r_b.transpose() * (r - r_ref);
  q_e.tail<3>() = so3::attitude_error(r_b, r_b_ref);
  return q_e;
}

}  // namespace amppi::se3
