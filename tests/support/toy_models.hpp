// Small models and costs with known answers, shared by the solver's tests and benchmarks:
// a 1-D double integrator, the gym Pendulum-v1 swing-up, and a do-nothing 6-D model.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Core>

namespace amppi::testing {

/// x = [position, velocity], u = acceleration; exact for u held over dt.
struct DoubleIntegrator {
  using State = Eigen::Vector2d;
  using Input = Eigen::Matrix<double, 1, 1>;
  State x = State::Zero();
  void reset(const State& s) { x = s; }
  void step(const Input& u, double dt) {
    x[0] += x[1] * dt + 0.5 * u[0] * dt * dt;
    x[1] += u[0] * dt;
  }
  [[nodiscard]] const State& state() const { return x; }
};

/// Drives the double integrator to `goal` at rest.
struct GoalCost {
  double goal = 1.0;
  [[nodiscard]] double stage(const Eigen::Vector2d& x, const Eigen::Matrix<double, 1, 1>& u,
                             double /*t*/) const {
    return 10.0 * (x[0] - goal) * (x[0] - goal) + x[1] * x[1] + 0.01 * u[0] * u[0];
  }
  [[nodiscard]] double terminal(const Eigen::Vector2d& x) const {
    return 100.0 * ((x[0] - goal) * (x[0] - goal) + x[1] * x[1]);
  }
};

/// Wraps an angle to [-pi, pi).
[[nodiscard]] inline double wrap_angle(double a) {
  return std::remainder(a, 2.0 * std::numbers::pi);
}

/// gym Pendulum-v1: g = 10, m = l = 1, theta = 0 upright, |theta_dot| <= 8, semi-implicit Euler.
struct Pendulum {
  using State = Eigen::Vector2d;  // [theta, theta_dot]
  using Input = Eigen::Matrix<double, 1, 1>;
  static constexpr double g = 10.0, m = 1.0, l = 1.0, max_speed = 8.0;
  State x = State::Zero();
  void reset(const State& s) { x = s; }
  void step(const Input& u, double dt) {
    const double torque = std::clamp(u[0], -2.0, 2.0);
    double w = x[1] + (3.0 * g / (2.0 * l) * std::sin(x[0]) + 3.0 / (m * l * l) * torque) * dt;
    w = std::clamp(w, -max_speed, max_speed);
    x[0] = x[0] + w * dt;
    x[1] = w;
  }
  [[nodiscard]] const State& state() const { return x; }
};

/// gym's reward, negated: theta^2 + 0.1 theta_dot^2 + 0.001 u^2 with theta wrapped.
struct SwingUpCost {
  [[nodiscard]] double stage(const Eigen::Vector2d& x, const Eigen::Matrix<double, 1, 1>& u,
                             double /*t*/) const {
    const double th = wrap_angle(x[0]);
    return th * th + 0.1 * x[1] * x[1] + 0.001 * u[0] * u[0];
  }
  [[nodiscard]] double terminal(const Eigen::Vector2d& x) const {
    const double th = wrap_angle(x[0]);
    return th * th + 0.1 * x[1] * x[1];
  }
};

/// A model whose step does nothing: measures the solver's own cost per sample-step.
struct NullModel6 {
  using State = double;
  using Input = Eigen::Matrix<double, 6, 1>;
  State x = 0.0;
  void reset(const State& s) { x = s; }
  void step(const Input& /*u*/, double /*dt*/) {}
  [[nodiscard]] const State& state() const { return x; }
};

/// A cost that reads the input, so that the sampling cannot be optimised away.
struct InputCost6 {
  [[nodiscard]] double stage(const double& /*x*/, const Eigen::Matrix<double, 6, 1>& u,
                             double /*t*/) const {
    return u[0];
  }
  [[nodiscard]] double terminal(const double& x) const { return x; }
};

}  // namespace amppi::testing
