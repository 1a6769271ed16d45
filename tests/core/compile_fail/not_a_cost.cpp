// Must not compile: the cost has no terminal(); the error must say so in one line.
#include "amppi/core/solver.hpp"

struct Model1 {
  using State = double;
  using Input = Eigen::Matrix<double, 1, 1>;
  void reset(const State& s) { x = s; }
  void step(const Input&, double) {}
  const State& state() const { return x; }
  State x = 0;
};
struct NoTerminal {
  double stage(const double&, const Eigen::Matrix<double, 1, 1>&, double) const { return 0; }
};
int main() {
  amppi::Solver<Model1, NoTerminal> solver(Model1{}, NoTerminal{}, amppi::SolverConfig{});
}
