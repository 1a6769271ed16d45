// Must not compile: the model lacks step(); the error must say so in one line.
#include "amppi/core/solver.hpp"

struct NoStep {
  using State = double;
  using Input = Eigen::Matrix<double, 1, 1>;
  void reset(const State&) {}
  const State& state() const { return x; }
  State x = 0;
};
struct AnyCost {
  double stage(const double&, const Eigen::Matrix<double, 1, 1>&, double) const { return 0; }
  double terminal(const double&) const { return 0; }
};
int main() { amppi::Solver<NoStep, AnyCost> solver(NoStep{}, AnyCost{}, amppi::SolverConfig{}); }
