// Must not compile: a dynamic-size input would allocate in every rollout step.
#include "amppi/core/solver.hpp"

struct DynamicInput {
  using State = double;
  using Input = Eigen::VectorXd;
  void reset(const State& s) { x = s; }
  void step(const Input&, double) {}
  const State& state() const { return x; }
  State x = 0;
};
struct AnyCost {
  double stage(const double&, const Eigen::VectorXd&, double) const { return 0; }
  double terminal(const double&) const { return 0; }
};
int main() {
  amppi::Solver<DynamicInput, AnyCost> solver(DynamicInput{}, AnyCost{}, amppi::SolverConfig{});
}
