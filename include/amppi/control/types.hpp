// Fixed-size 6-D types of the control layer: wrenches [force; torque] and twists [v; omega].
#pragma once

#include <Eigen/Core>

namespace amppi {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

}  // namespace amppi
