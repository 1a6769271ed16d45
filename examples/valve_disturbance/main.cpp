// The paper's valve experiment with disturbances (section V-B 2, Fig. 8): a continuously
// advancing reference while a force lifts the end-effector off the valve several times; the AM
// must regain contact and resume the rotation after each.
#include <cmath>
#include <cstdio>
#include <vector>

#include "cli.hpp"
#include "settings.hpp"
#include "valve_task.hpp"

using namespace amppi;
using namespace amppi::examples;
using runtime::Mode;

int main(int argc, char** argv) {
  return guarded_main(argv[0], [&] {
    const Options options = parse_options(
        argc, argv, "the paper's valve experiment with disturbances (continuous rotation)",
        "valve_disturbance");
    Config config = load_config(options);
    const double rate = config.get<double>("task.reference_rate", 0.4, positive());
    const double lead = config.get<double>("task.reference_lead", 0.5, non_negative());
    const double interaction_time = config.get<double>("task.interaction_duration", 40.0, positive());
    // The paper's lifts: three of 8 N upwards, 1.5 s each, 10 s apart from 8 s on.
    const std::vector<runtime::Disturbance> disturbances =
        read_disturbances(config, {.count = 3});
    const double resume_window = config.get<double>("task.resume_window", 5.0, positive());
    const double resume_angle = config.get<double>("task.resume_angle", 0.5, positive());

    // o* advances at `rate` from `lead` ahead of where the valve was when the interaction began.
    auto start_angle = std::make_shared<double>(std::nan(""));
    ValveReference reference = [=](double t, const InteractionState& x) {
      if (std::isnan(*start_angle)) *start_angle = x.object_angle;
      return *start_angle + lead + rate * t;
    };
    runtime::ModeRule<InteractionState> interaction;
    interaction.max_time = interaction_time;
    ValveScenario scene = make_valve_scenario(config, "valve_disturbance", reference, interaction);
    ValveTask& task = scene.task;
    const SolverConfig solver = read_solver(config, 4.0, 1.0);
    runtime::RuntimeConfig rt = read_runtime(config, options.realtime);
    rt.duration = config.get<double>("task.duration", 8.0 + interaction_time + 6.0, run_duration());
    const int log_every = config.get<int>("log.every", 1, at_least(1));
    if (finish_config(config, options, "amppi_valve_disturbance")) return 0;
    // Disturbances are timed from the start of the run; the approach takes a few seconds.
    rt.disturbances = disturbances;

    const double force = disturbances.empty() ? 0.0 : disturbances.front().force.norm();
    const double length =
        disturbances.empty() ? 0.0 : disturbances.front().end - disturbances.front().start;
    std::printf(
        "valve_disturbance: o* advancing at %.2f rad/s, %zu disturbances of %.1f N for %.1f s\n",
        rate, disturbances.size(), force, length);
    const RunRecord run = run_experiment(task, scene.meta, options, solver, rt, log_every,
                                         config.resolved());
    print_timing(run);

    // After each disturbance: the valve turns on by resume_angle within resume_window.
    const auto angle_at = [&](double t) {
      double a = std::nan("");
      for (const auto& s : run.samples) {
        if (s.time > t) break;
        a = s.state.object_angle;
      }
      return a;
    };
    const auto lost_contact = [&](const runtime::Disturbance& d) {
      for (const auto& s : run.samples) {
        if (s.time >= d.start && s.time < d.end && !s.state.hook_contact &&
            (s.state.end_effector - s.state.object_point).norm() > 0.03) {
          return true;
        }
      }
      return false;
    };
    std::vector<Criterion> criteria;
    for (std::size_t i = 0; i < rt.disturbances.size(); ++i) {
      const auto& d = rt.disturbances[i];
      const double before = angle_at(d.end);
      const double after = angle_at(d.end + resume_window);
      const bool ok = std::isfinite(before) && std::isfinite(after) && after - before >= resume_angle;
      char text[192];
      std::snprintf(text, sizeof text, "%+.2f rad in the %.1f s after it ended (at %.1f s)%s",
                    after - before, resume_window, d.end,
                    lost_contact(d) ? "; the hook was lifted off" : "; the hook stayed on");
      criteria.push_back({"rotation resumes after disturbance " + std::to_string(i + 1), ok, text});
    }
    criteria.push_back(to_criterion(contact_criterion(run, "valve", scene.contact)));
    return report("valve_disturbance", criteria);
  });
}
