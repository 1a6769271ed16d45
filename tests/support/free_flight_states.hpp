// A free-flight state in motion, with the reference off the body, shared by the free-flight
// model's tests and the control benchmarks.
#pragma once

#include <Eigen/Core>

#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight.hpp"

namespace amppi::testing {

/// Body moving and turning, reference 5 cm and 0.05 rad away with its own twist.
inline FreeFlightState moving_state() {
  FreeFlightState x;
  x.body.position = Eigen::Vector3d(0.1, -0.2, 1.0);
  x.body.attitude = so3::exp(Eigen::Vector3d(0.05, -0.03, 0.4));
  x.body.linear_velocity = Eigen::Vector3d(0.5, 0.1, -0.05);
  x.body.angular_velocity = Eigen::Vector3d(0.1, -0.2, 0.6);
  x.reference.position = Eigen::Vector3d(0.15, -0.2, 1.02);
  x.reference.attitude = so3::exp(Eigen::Vector3d(0.0, 0.0, 0.45));
  x.reference.linear_velocity = Eigen::Vector3d(0.6, 0.0, 0.0);
  x.reference.angular_velocity = Eigen::Vector3d(0.0, 0.0, 0.7);
  return x;
}

}  // namespace amppi::testing
