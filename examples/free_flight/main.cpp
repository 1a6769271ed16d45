// Free flight: MPPI plans reference accelerations for the impedance-controlled AM and flies it
// from hover to a goal 2 m away with a 90 deg yaw turn; logs a CSV and exits non-zero unless it
// arrived (position error < 5 cm, attitude error < 3 deg, held until the end).
//
// The loop is the simplest closed loop: every planner step (15 ms) the solver is updated from
// the plant's state and the first planned a_r drives the plant, another FreeFlightModel (the
// same closed-loop dynamics: 4 controller periods of eq. (10) on eqs. (1)-(4) per step).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "amppi/core/solver.hpp"
#include "amppi/lie/so3.hpp"
#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_cost.hpp"
#include "checked_file.hpp"
#include "cli.hpp"
#include "config.hpp"
#include "settings.hpp"
#include "stop_signals.hpp"

namespace {

using amppi::FreeFlightCost;
using amppi::FreeFlightModel;
using amppi::FreeFlightState;
using amppi::Vector6d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

int run(int argc, char** argv) {
  const auto options = amppi::examples::parse_options(
      argc, argv, "MPPI flies the AM from hover to a goal pose (free flight)", "free_flight");
  amppi::examples::Config config = amppi::examples::load_config(options);
  if (options.realtime) {
    // This example steps the solver in a plain loop (no runtime): there is no wall clock to run on.
    throw amppi::examples::ConfigError(
        "--realtime: the free-flight example runs the solver in a plain loop on the simulated "
        "clock only; the door and valve examples run in real time");
  }

  // Scenario: hover at `start`, goal 2 m away with yaw +90 deg (Table II free-flight weights).
  const Vector3d start = config.get_vector3("start.position", Vector3d(0.0, 0.0, 1.0));
  const Vector3d goal = config.get_vector3("goal.position", Vector3d(2.0, 0.0, 1.0));
  const double goal_yaw_deg = config.get<double>("goal.yaw_deg", 90.0);
  const double duration = config.get<double>("duration", 5.0, amppi::examples::run_duration());
  const double position_tolerance =
      config.get<double>("tolerance.position", 0.05, amppi::examples::positive());
  const double attitude_tolerance_deg =
      config.get<double>("tolerance.attitude_deg", 3.0, amppi::examples::positive());
  amppi::SolverConfig solver_config = amppi::examples::read_solver(config, 2.0, 3.0);
  amppi::FreeFlightParams params;
  params.controller_substeps =
      config.get<int>("model.controller_substeps", 4,
                      amppi::examples::between(1, amppi::examples::RunLimits::physics_substeps));
  const Matrix3d goal_attitude = amppi::so3::exp(Vector3d(0.0, 0.0, goal_yaw_deg * M_PI / 180.0));
  FreeFlightCost cost(goal, goal_attitude);
  cost.pose().position_weight = config.get<double>("cost.Q_pos", 20.0);
  cost.pose().attitude_weight = config.get<double>("cost.Q_att", 10.0);
  if (amppi::examples::finish_config(config, options, "amppi_free_flight")) return 0;

  FreeFlightModel plant(params);
  FreeFlightState x0;
  x0.body.position = start;
  x0.reference.position = start;
  plant.reset(x0);
  amppi::Solver<FreeFlightModel, FreeFlightCost> solver(plant, cost, solver_config);

  amppi::examples::CheckedFile log_file(options.output);
  std::ofstream& log = log_file.stream();
  log << "time,x,y,z,qw,qx,qy,qz,ref_x,ref_y,ref_z,ref_qw,ref_qx,ref_qy,ref_qz,"
         "position_error,attitude_error_deg,cost";
  for (const auto name : FreeFlightCost::names) log << ",cost_" << name;
  log << ",optimization_s\n";
  log_file.flush_and_check();  // an output that takes no data fails now, not after the run

  const double dt = solver_config.dt;
  const int steps = static_cast<int>(std::lround(duration / dt));
  double arrival = -1.0;  // first time inside the tolerance, reset whenever it leaves
  double position_error = 0.0, attitude_error_deg = 0.0;
  const amppi::examples::StopSignals stop;
  double stopped_at = -1.0;  // SIGINT or SIGTERM: the time of the last row written
  for (int i = 0; i <= steps; ++i) {
    const double t = i * dt;
    const FreeFlightState& x = plant.state();
    position_error = (x.body.position - goal).norm();
    attitude_error_deg = amppi::so3::angle_between(x.body.attitude, goal_attitude) * 180.0 / M_PI;
    const bool inside =
        position_error < position_tolerance && attitude_error_deg < attitude_tolerance_deg;
    if (!inside) {
      arrival = -1.0;
    } else if (arrival < 0.0) {
      arrival = t;
    }
    double optimization_s = 0.0;
    Vector6d a_r = Vector6d::Zero();
    if (i < steps) {
      solver.update(x, t);
      optimization_s = solver.update_seconds();
      a_r = solver.inputs().front();
    }
    const auto terms = cost.stage_terms(x, a_r, t);
    const Eigen::Quaterniond q = amppi::so3::to_quaternion(x.body.attitude);
    const Eigen::Quaterniond q_r = amppi::so3::to_quaternion(x.reference.attitude);
    log << t << ',' << x.body.position.x() << ',' << x.body.position.y() << ','
        << x.body.position.z() << ',' << q.w() << ',' << q.x() << ',' << q.y() << ',' << q.z()
        << ',' << x.reference.position.x() << ',' << x.reference.position.y() << ','
        << x.reference.position.z() << ',' << q_r.w() << ',' << q_r.x() << ',' << q_r.y() << ','
        << q_r.z() << ',' << position_error << ',' << attitude_error_deg << ','
        << cost.stage(x, a_r, t);
    for (const double v : terms) log << ',' << v;
    log << ',' << optimization_s << '\n';
    log_file.check();
    if (stop.requested()) {
      stopped_at = t;
      break;
    }
    if (!options.quiet && i % 66 == 0) {
      std::printf("t = %5.2f s  position error %.4f m  attitude error %6.2f deg\n", t,
                  position_error, attitude_error_deg);
    }
    if (i < steps) plant.step(a_r, dt);
  }

  log_file.finish();
  if (stopped_at >= 0.0) {
    char what[120];
    std::snprintf(what, sizeof what, " at t = %.2f s: ", stopped_at);
    throw amppi::examples::Interrupted(
        stop.signal(), "interrupted by " + stop.name() + what + "the log " + options.output +
                           " holds the run so far; the criterion was not judged");
  }
  char detail[200];
  std::snprintf(detail, sizeof detail, "at t = %.2f s: %.4f m (< %.3f), %.3f deg (< %.1f); %s",
                duration, position_error, position_tolerance, attitude_error_deg,
                attitude_tolerance_deg,
                arrival >= 0.0 ? ("inside since t = " + std::to_string(arrival) + " s").c_str()
                               : "not inside at the end");
  std::printf("log written to %s\n", options.output.c_str());
  return amppi::examples::report(
      "free_flight", std::vector<amppi::examples::Criterion>{
                         {"arrived at the goal and stayed", arrival >= 0.0, detail}});
}

}  // namespace

int main(int argc, char** argv) {
  return amppi::examples::guarded_main(argv[0], [&] { return run(argc, argv); });
}
