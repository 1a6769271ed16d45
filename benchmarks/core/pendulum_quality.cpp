// Solver quality on gym's Pendulum-v1 swing-up, not speed: for each weighting setting, the
// closed loop from hanging (K = 1000, N = 15, 1 iteration, noise variance 10, |u| <= 2, 200
// steps of 0.05 s) over 10 seeds; prints the median step at which the pendulum is first within
// 0.1 rad of upright and the median total cost (gym's, summed over the 200 steps).
//   ./build/release/benchmarks/core/pendulum_quality
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "amppi/core/solver.hpp"
#include "toy_models.hpp"

namespace {

using namespace amppi;
using testing::Pendulum;
using testing::SwingUpCost;

struct Setting {
  std::string name;
  void (*apply)(SolverConfig&);
};

struct Outcome {
  double upright_step;  // 200 when never
  double total_cost;
};

Outcome run(const SolverConfig& base, std::uint64_t seed) {
  SolverConfig cfg = base;
  cfg.seed = seed;
  Solver<Pendulum, SwingUpCost> solver(Pendulum{}, SwingUpCost{}, cfg);
  Pendulum plant;
  plant.reset(Eigen::Vector2d(std::numbers::pi, 0.0));
  const SwingUpCost cost;
  Outcome o{200.0, 0.0};
  for (int k = 0; k < 200; ++k) {
    solver.update(plant.state(), k * cfg.dt);
    const Eigen::Matrix<double, 1, 1> u = solver.inputs().front();
    plant.step(u, cfg.dt);
    o.total_cost += cost.stage(plant.state(), u, 0.0);
    if (o.upright_step == 200.0 && std::abs(testing::wrap_angle(plant.state()[0])) < 0.1) {
      o.upright_step = k + 1;
    }
  }
  return o;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main() {
  SolverConfig base;
  base.rollouts = 1000;
  base.steps = 15;
  base.dt = 0.05;
  base.iterations = 1;
  base.noise_std = Eigen::VectorXd::Constant(1, std::sqrt(10.0));
  base.input_min = Eigen::VectorXd::Constant(1, -2.0);
  base.input_max = Eigen::VectorXd::Constant(1, 2.0);
  const std::vector<Setting> settings = {
      {"range_normalized, h = 10 (the default before 0.1.0)",
       [](SolverConfig& c) { c.inverse_temperature = 10.0; }},
      {"default (range_normalized, h = 20)", [](SolverConfig&) {}},
      {"range_normalized, h = 40", [](SolverConfig& c) { c.inverse_temperature = 40.0; }},
      {"fixed_lambda, lambda = 1",
       [](SolverConfig& c) { c.weighting = Weighting::fixed_lambda; c.lambda = 1.0; }},
      {"fixed_lambda 1 + control cost 1",
       [](SolverConfig& c) {
         c.weighting = Weighting::fixed_lambda;
         c.lambda = 1.0;
         c.control_cost_lambda = 1.0;
       }},
      {"adaptive, ESS 10 %", [](SolverConfig& c) { c.weighting = Weighting::adaptive; }},
      {"adaptive, ESS 2 %",
       [](SolverConfig& c) { c.weighting = Weighting::adaptive; c.target_ess_fraction = 0.02; }},
  };
  std::printf("| setting | upright at step (median of 10) | total cost (median) |\n|---|---|---|\n");
  for (const Setting& s : settings) {
    SolverConfig cfg = base;
    s.apply(cfg);
    std::vector<double> steps, costs;
    for (std::uint64_t seed = 0; seed < 10; ++seed) {
      const Outcome o = run(cfg, seed);
      steps.push_back(o.upright_step);
      costs.push_back(o.total_cost);
    }
    std::printf("| %s | %.1f | %.0f |\n", s.name.c_str(), median(steps), median(costs));
  }
  return 0;
}
