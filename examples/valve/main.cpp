// The paper's valve experiment with alternating references (section V-B 1, Fig. 7): after the
// approach, o_v* = 6 rad and 0 alternately, each switched once reached, six rotations in a row.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "cli.hpp"
#include "settings.hpp"
#include "valve_task.hpp"

using namespace amppi;
using namespace amppi::examples;
using runtime::Mode;

namespace {

/// Alternates o* between `high` and `low`, switching once |o - o*| < tolerance has held for
/// `hold` seconds; records when each reference was reached.
struct Alternation {
  double high = 6.0, low = 0.0, tolerance = 0.2, hold = 0.5;
  int rotations = 6;
  int reached = 0;
  double within_since = std::nan("");
  std::vector<double> reach_times;

  double current() const { return reached % 2 == 0 ? high : low; }
  double operator()(double t, const InteractionState& x) {
    if (reached < rotations) {
      if (std::abs(x.object_angle - current()) < tolerance) {
        if (std::isnan(within_since)) within_since = t;
        if (t - within_since >= hold) {
          ++reached;
          reach_times.push_back(t);
          within_since = std::nan("");
        }
      } else {
        within_since = std::nan("");
      }
    }
    const int i = std::min(reached, rotations - 1);  // after the last: hold it
    return i % 2 == 0 ? high : low;
  }
};

}  // namespace

int main(int argc, char** argv) {
  return guarded_main(argv[0], [&] {
    const Options options = parse_options(
        argc, argv, "the paper's valve experiment (alternating references 6 rad and 0)", "valve");
    Config config = load_config(options);
    auto alternation = std::make_shared<Alternation>();
    alternation->high = config.get<double>("task.high_reference", 6.0);
    alternation->low = config.get<double>("task.low_reference", 0.0);
    alternation->tolerance = config.get<double>("task.tolerance", 0.2, positive());
    alternation->hold = config.get<double>("task.hold_time", 0.5, non_negative());
    alternation->rotations = config.get<int>("task.rotations", 6, at_least(1));
    const double per_rotation = config.get<double>("task.rotation_timeout", 25.0, positive());

    runtime::ModeRule<InteractionState> interaction;
    interaction.max_time = per_rotation * alternation->rotations;
    interaction.criterion = [alternation](const InteractionState&, double) {
      return alternation->reached >= alternation->rotations;
    };
    ValveScenario scene = make_valve_scenario(
        config, "valve", [alternation](double t, const InteractionState& x) { return (*alternation)(t, x); },
        interaction);
    ValveTask& task = scene.task;
    const SolverConfig solver = read_solver(config, 4.0, 1.0);
    runtime::RuntimeConfig rt = read_runtime(config, options.realtime);
    rt.duration = config.get<double>("task.duration", 8.0 + interaction.max_time + 6.0, run_duration());
    rt.disturbances = read_disturbances(config);  // none unless disturbance.count is set
    const int log_every = config.get<int>("log.every", 1, at_least(1));
    if (finish_config(config, options, "amppi_valve")) return 0;

    std::printf("valve: K = %d rollouts x %d iterations x %d steps, %d threads, references %.1f / %.1f rad\n",
                solver.rollouts, solver.iterations, solver.steps, solver.threads, alternation->high,
                alternation->low);
    const RunRecord run = run_experiment(task, scene.meta, options, solver, rt, log_every,
                                         config.resolved());
    print_timing(run);

    std::vector<Criterion> criteria;
    for (int i = 0; i < alternation->rotations; ++i) {
      const bool ok = i < alternation->reached;
      char text[128];
      if (ok) {
        std::snprintf(text, sizeof text, "within %.2f rad at t = %.2f s", alternation->tolerance,
                      alternation->reach_times[static_cast<std::size_t>(i)]);
      } else {
        std::snprintf(text, sizeof text, "not reached");
      }
      criteria.push_back({"reference " + std::to_string(i + 1) + " (" +
                              std::to_string(i % 2 == 0 ? alternation->high : alternation->low).substr(0, 4) +
                              " rad)",
                          ok, text});
    }
    criteria.push_back(to_criterion(contact_criterion(run, "valve", scene.contact)));
    return report("valve", criteria);
  });
}
