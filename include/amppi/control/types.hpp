// Fixed-size 6-D types of the control layer: wrenches [force; torque] and twists [v; omega].
#pragma once

#include <Eigen/Core>

namespace amppi {

/// A 6-vector: a wrench [force; torque] or a twist [v; omega]; each use states its frame.
using Vector6d = Eigen::Matrix<double, 6, 1>;
/// A 6x6 matrix, e.g. an inertia or gain acting on a Vector6d.
using Matrix6d = Eigen::Matrix<double, 6, 6>;

}  // namespace amppi
