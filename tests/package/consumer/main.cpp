// A user's program: a model of its own, solved by amppi's MPPI. Exits 0 when it converges.
// It also checks that amppi/version.hpp carries the version CMake found amppi at.
#include <amppi/core/solver.hpp>
#include <amppi/version.hpp>

#include <cmath>
#include <cstdio>
#include <string_view>

#define CONSUMER_TEXT(x) #x
#define CONSUMER_NUMBER_TEXT(x) CONSUMER_TEXT(x)
static_assert(std::string_view(AMPPI_VERSION) ==
                  CONSUMER_NUMBER_TEXT(AMPPI_VERSION_MAJOR) "." CONSUMER_NUMBER_TEXT(
                      AMPPI_VERSION_MINOR) "." CONSUMER_NUMBER_TEXT(AMPPI_VERSION_PATCH),
              "AMPPI_VERSION must be MAJOR.MINOR.PATCH of the three number macros");
static_assert(std::string_view(AMPPI_VERSION) == AMPPI_CONSUMER_EXPECTED_VERSION,
              "amppi/version.hpp differs from project(amppi VERSION ...) in CMakeLists.txt");

#ifdef AMPPI_CONSUMER_WITH_BULLET
#include <btBulletDynamicsCommon.h>
static_assert(sizeof(btScalar) == sizeof(double), "amppi::bullet must carry BT_USE_DOUBLE_PRECISION");
#endif

struct Cart {  // x = [position, velocity], u = force on a unit mass
  using State = Eigen::Vector2d;
  using Input = Eigen::Matrix<double, 1, 1>;
  State x = State::Zero();
  void reset(const State& s) { x = s; }
  void step(const Input& u, double dt) {
    x[1] += u[0] * dt;
    x[0] += x[1] * dt;
  }
  const State& state() const { return x; }
};

struct ReachOne {
  double stage(const Eigen::Vector2d& x, const Eigen::Matrix<double, 1, 1>&, double) const {
    return (x[0] - 1.0) * (x[0] - 1.0) + 0.1 * x[1] * x[1];
  }
  double terminal(const Eigen::Vector2d& x) const { return 10.0 * stage(x, {}, 0.0); }
};

int main() {
  std::printf("amppi %s\n", AMPPI_VERSION);
  amppi::SolverConfig cfg;
  cfg.rollouts = 200;
  cfg.steps = 40;
  cfg.dt = 0.05;
  cfg.noise_std = Eigen::VectorXd::Constant(1, 1.0);
  amppi::Solver<Cart, ReachOne> solver(Cart{}, ReachOne{}, cfg);
  Cart plant;
  for (int i = 0; i < 100; ++i) {
    solver.update(plant.state(), i * cfg.dt);
    plant.step(solver.inputs().front(), cfg.dt);
  }
  std::printf("position %.3f\n", plant.state()[0]);
  return std::abs(plant.state()[0] - 1.0) < 0.1 ? 0 : 1;
}
