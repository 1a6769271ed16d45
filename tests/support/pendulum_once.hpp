// The gym Pendulum-v1 swing-up written once, as amppi::TemplatedModel and amppi::TemplatedCost
// run it: the dynamics of testing::Pendulum and the cost of testing::SwingUpCost, with amppi's
// own sin and angle wrap (lane_math.hpp) in place of the C library's.
#pragma once

#include "amppi/core/lane_math.hpp"
#include "amppi/core/templated_model.hpp"

namespace amppi::testing {

/// theta'' = 3 g / (2 l) sin(theta) + 3 / (m l^2) u, |u| <= 2, |theta'| <= 8, semi-implicit Euler.
struct PendulumDynamics {
  static constexpr int state_size = 2;  // [theta, theta_dot], theta = 0 upright
  static constexpr int input_size = 1;  // torque
  static constexpr double g = 10.0, m = 1.0, l = 1.0, max_speed = 8.0;

  template <class X, class U>
  void step(X& x, const U& u, double dt) const {
    using amppi::lane_math::clamp;  // for doubles and for lanes
    using amppi::lane_math::sin;
    const auto torque = clamp(u[0], -2.0, 2.0);
    auto w = x[1] + (3.0 * g / (2.0 * l) * sin(x[0]) + 3.0 / (m * l * l) * torque) * dt;
    w = clamp(w, -max_speed, max_speed);
    x[0] = x[0] + w * dt;
    x[1] = w;
  }
};

/// gym's reward, negated: theta^2 + 0.1 theta_dot^2 + 0.001 u^2, theta wrapped to [-pi, pi).
struct SwingUpTerms {
  template <class X, class U>
  auto stage(const X& x, const U& u, double /*t*/) const {
    const auto th = amppi::lane_math::wrap_angle(x[0]);
    return th * th + 0.1 * x[1] * x[1] + 0.001 * u[0] * u[0];
  }
  template <class X>
  auto terminal(const X& x) const {
    const auto th = amppi::lane_math::wrap_angle(x[0]);
    return th * th + 0.1 * x[1] * x[1];
  }
};

using PendulumOnce = TemplatedModel<PendulumDynamics>;
using SwingUpOnce = TemplatedCost<SwingUpTerms>;

}  // namespace amppi::testing
