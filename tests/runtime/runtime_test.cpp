// Tests of the planning-and-control runtime on the free-flight model: release rate, the hold
// window's continuity, late optimizations, mode transitions, validation, and real time.
#include "amppi/runtime/runtime.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "amppi/models/free_flight.hpp"
#include "amppi/models/free_flight_cost.hpp"

namespace amppi::runtime {
namespace {

using FlightRuntime = Runtime<FreeFlightModel, FreeFlightCost, FreeFlightPlant>;

SolverConfig planner_config() {
  SolverConfig cfg;
  cfg.rollouts = 64;
  cfg.steps = 40;
  cfg.dt = 0.015;
  cfg.iterations = 2;
  cfg.noise_std = (Eigen::VectorXd(6) << 0.5, 0.5, 0.5, 0.9, 0.9, 0.9).finished();
  cfg.input_min = Eigen::VectorXd::Constant(6, -3.0);
  cfg.input_max = Eigen::VectorXd::Constant(6, 3.0);
  cfg.caching_fraction = 0.3;
  cfg.smoothing_window = 11;
  return cfg;
}

struct Fixture {
  FreeFlightModel model;
  FreeFlightPlant plant;
  Planner<FreeFlightModel, FreeFlightCost> planner{model, FreeFlightCost{}, planner_config()};
  Eigen::Vector3d goal{1.0, 0.0, 0.0};
  ModeMachine<FreeFlightState> modes;
  FlightRuntime::CostForMode cost_for_mode = [this](Mode m, double, const FreeFlightState&) {
    return FreeFlightCost(m == Mode::retreat ? Eigen::Vector3d::Zero() : goal,
                          Eigen::Matrix3d::Identity());
  };
};

TEST(Runtime, ReleasesAtTheConfiguredRateWithAContinuousReference) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 2.0;
  cfg.fixed_latency = 0.04;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  const RunSummary s = runtime.simulate();
  ASSERT_EQ(s.release_times.size(), 20u);  // 0.1, 0.2, ..., 2.0
  for (std::size_t i = 0; i < s.release_times.size(); ++i) {
    EXPECT_NEAR(s.release_times[i], 0.1 * static_cast<double>(i + 1), 1e-9);
  }
  EXPECT_EQ(s.late, 0);
  // The hold window makes the new trajectory start where the old one is at the release.
  EXPECT_LT(s.max_position_jump, 1e-9);
  EXPECT_LT(s.max_attitude_jump, 1e-9);
  // And it flies towards the goal.
  EXPECT_GT(f.plant.body().position.x(), 0.3);
}

TEST(Runtime, IsDeterministicOnTheSimulatedClock) {
  RuntimeConfig cfg;
  cfg.duration = 1.0;
  Fixture a, b;
  FlightRuntime ra(a.planner, a.plant, a.model.controller(), a.modes, a.cost_for_mode, cfg);
  FlightRuntime rb(b.planner, b.plant, b.model.controller(), b.modes, b.cost_for_mode, cfg);
  ra.simulate();
  rb.simulate();
  EXPECT_EQ(a.plant.body().position, b.plant.body().position);
  EXPECT_EQ(a.plant.body().attitude, b.plant.body().attitude);
}

TEST(Runtime, LateOptimizationKeepsThePreviousTrajectory) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 1.5;
  cfg.fixed_latency = 0.04;
  // Plan 4 takes 0.3 s: far past the release it was held for.
  cfg.latency_function = [](std::uint64_t seq, double) { return seq == 4 ? 0.3 : 0.04; };
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  std::vector<PlanRecord> plans;
  std::vector<ReleaseRecord> releases;
  runtime.on_plan = [&](const PlanRecord& p) { plans.push_back(p); };
  runtime.on_release = [&](const ReleaseRecord& r) { releases.push_back(r); };
  const RunSummary s = runtime.simulate();
  EXPECT_EQ(s.late, 1);
  const auto late = std::find_if(plans.begin(), plans.end(),
                                 [](const PlanRecord& p) { return p.outcome == PlanOutcome::late; });
  ASSERT_NE(late, plans.end());
  EXPECT_EQ(late->sequence, 4u);
  // No release while plan 4 was computing: the controller kept the last trajectory.
  for (const auto& r : releases) {
    EXPECT_FALSE(r.time > late->release_time + 1e-9 && r.time < late->ready_time - 1e-9)
        << "released at " << r.time;
    EXPECT_NE(r.sequence, 4u);
  }
  // After the rewind the next releases are continuous again.
  EXPECT_LT(s.max_position_jump, 1e-9);
  EXPECT_GE(s.released, 10);
}

TEST(Runtime, ModeTransitionsFollowTheirCriteria) {
  Fixture f;
  ModeRule<FreeFlightState> approach;
  approach.criterion = [&](const FreeFlightState& x, double) {
    return (x.body.position - f.goal).norm() < 0.05;
  };
  approach.hold_time = 0.2;
  approach.max_time = 8.0;
  ModeRule<FreeFlightState> interaction;
  interaction.max_time = 0.5;  // by time
  ModeRule<FreeFlightState> retreat;
  retreat.criterion = [](const FreeFlightState& x, double) { return x.body.position.norm() < 0.05; };
  retreat.max_time = 8.0;
  f.modes = ModeMachine<FreeFlightState>(approach, interaction, retreat);
  RuntimeConfig cfg;
  cfg.duration = 20.0;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  const RunSummary s = runtime.simulate();
  const auto& tr = f.modes.transitions();
  ASSERT_EQ(tr.size(), 3u);
  EXPECT_EQ(tr[0].reason, "criterion");
  EXPECT_EQ(tr[1].reason, "time");
  EXPECT_NEAR(tr[1].time - tr[0].time, 0.5, 0.0041);  // within one controller period
  EXPECT_EQ(tr[2].reason, "criterion");
  EXPECT_EQ(f.modes.mode(), Mode::done);
  EXPECT_NEAR(s.end_time, tr[2].time, 1e-9);  // stop_when_done
  EXPECT_LT(f.plant.body().position.norm(), 0.06);
}

TEST(Runtime, DisturbancePushesTheEndEffector) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 1.0;
  cfg.disturbances = {{0.2, 0.6, Eigen::Vector3d(0.0, 0.0, 20.0)}};
  int disturbed_ticks = 0;
  double zmax = 0.0;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  runtime.on_tick = [&](const TickRecord<FreeFlightState>& r) {
    if (r.disturbed) ++disturbed_ticks;
    zmax = std::max(zmax, r.estimate.body.position.z());
  };
  runtime.simulate();
  EXPECT_NEAR(disturbed_ticks, 100, 1);  // 0.4 s at 250 Hz
  EXPECT_GT(zmax, 0.05);  // lifted against the impedance
}

TEST(Runtime, RejectsBadConfiguration) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.rates.controller = 300.0;  // not a divisor of 1 kHz
  EXPECT_THROW(FlightRuntime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg),
               std::invalid_argument);
  cfg = {};
  cfg.duration = -1.0;
  try {
    FlightRuntime r(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("duration"), std::string::npos);
  }
}

// Nothing here depends on how fast the machine is: how many plans finish in a second of wall
// clock is the benchmark's business. A loaded machine may finish none in time; the summary must
// still add up.
TEST(Runtime, RunsInRealTimeWithAConsistentSummary) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 0.5;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  int ticks = 0;
  double last_tick = -1.0;
  bool ticks_in_order = true;
  runtime.on_tick = [&](const TickRecord<FreeFlightState>& r) {
    ticks_in_order = ticks_in_order && r.time > last_tick;
    last_tick = r.time;
    ++ticks;
  };
  const RunSummary s = runtime.run_realtime();
  // Every controller period ran or was skipped (a whole period late), whatever the wall clock
  // did.
  EXPECT_EQ(s.control_periods, 126);  // 0, 4 ms, ..., 500 ms
  EXPECT_EQ(ticks + s.control_skipped, 126);
  EXPECT_LE(s.control_skipped, s.control_overruns);
  EXPECT_TRUE(ticks_in_order);
  EXPECT_NEAR(s.end_time, 0.5, 1e-9);
  EXPECT_EQ(s.optimization_seconds.size(), static_cast<std::size_t>(s.plans));
  EXPECT_EQ(s.release_times.size(), static_cast<std::size_t>(s.released));
  EXPECT_LE(s.released + s.superseded + s.late + s.rejected, s.plans);
  EXPECT_TRUE(std::is_sorted(s.release_times.begin(), s.release_times.end()));
  for (double t : s.release_times) {
    EXPECT_NEAR(t * 10.0, std::round(t * 10.0), 1e-9);  // on the 10 Hz release grid
    EXPECT_LE(t, 0.5 + 1e-9);
  }
  for (double seconds : s.optimization_seconds) EXPECT_GT(seconds, 0.0);
  // (No count of late or rejected plans: on a slow machine the measured latencies, and with
  // them the plans' targets, grow until plans miss their release or outlast their horizon.)
  EXPECT_TRUE(f.plant.body().all_finite());
}

// A controller period that takes 150 ms (a stall: the process was descheduled, say) leaves the
// periods it covered skipped, the wrench held, rather than run back to back afterwards. Only
// lower bounds on the wall clock: a slower machine skips more, never fewer.
TEST(Runtime, AStalledControllerSkipsTheMissedPeriodsInsteadOfReplayingThem) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 0.6;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  std::vector<double> times;
  bool stalled = false;
  runtime.on_tick = [&](const TickRecord<FreeFlightState>& r) {
    times.push_back(r.time);
    if (!stalled && r.time >= 0.2) {
      stalled = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
    }
  };
  const RunSummary s = runtime.run_realtime();
  EXPECT_EQ(s.control_periods, 151);
  EXPECT_EQ(static_cast<int>(times.size()) + s.control_skipped, 151);
  EXPECT_GE(s.control_skipped, 30);  // 150 ms of 4 ms periods, less the one run after
  EXPECT_GE(s.control_overruns, s.control_skipped);
  double largest_gap = 0.0;
  for (std::size_t i = 1; i < times.size(); ++i) {
    largest_gap = std::max(largest_gap, times[i] - times[i - 1]);
  }
  EXPECT_GE(largest_gap, 0.12);  // the stall's periods never ran
  EXPECT_TRUE(f.plant.body().all_finite());
}

// RuntimeConfig::scheduling: what was asked is what the summary reports and what the threads
// got; the caller's own scheduling is left as it was.
TEST(Runtime, RealTimeSchedulingPutsTheControllerAheadAndSaysHow) {
  Fixture f;
  SolverConfig two = planner_config();
  two.threads = 2;
  Planner<FreeFlightModel, FreeFlightCost> planner(f.model, FreeFlightCost{}, two);
  RuntimeConfig cfg;
  cfg.duration = 0.1;
  cfg.scheduling = Scheduling::none;
  const int base = this_thread_nice();
  {
    FlightRuntime runtime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    EXPECT_EQ(runtime.run_realtime().scheduling.substr(0, 9), "unchanged");
  }
  cfg.scheduling = Scheduling::automatic;
  {
    FlightRuntime runtime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    const std::string got = runtime.run_realtime().scheduling;
    const bool fifo = got == "controller SCHED_FIFO 50";
    EXPECT_TRUE(fifo || got.rfind("planner threads at nice +10 (SCHED_FIFO: ", 0) == 0) << got;
  }
#if defined(__linux__)
  int policy = -1;
  sched_param param{};
  ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &param), 0);
  EXPECT_EQ(policy, SCHED_OTHER);  // restored after the run
#endif
  cfg.scheduling = Scheduling::nice;
  cfg.planner_nice = 5;
  {
    FlightRuntime runtime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    const std::string got = runtime.run_realtime().scheduling;
    EXPECT_EQ(got.rfind("planner threads at nice +5", 0), 0u) << got;
    EXPECT_EQ(got.find("autogroup on") != std::string::npos, autogroup_enabled()) << got;
  }
#if defined(__linux__)
  std::vector<int> nice(2, -100);
  planner.solver().for_each_thread([&](int w) { nice[static_cast<std::size_t>(w)] = this_thread_nice(); });
  // Worker 1 is the solver's own thread; worker 0 here is this thread, which kept its value.
  EXPECT_GE(nice[1], std::min(19, base + 5));
  EXPECT_EQ(nice[0], base);
#endif
  cfg.realtime_priority = 0;
  EXPECT_THROW(FlightRuntime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg),
               std::invalid_argument);
  cfg.realtime_priority = 50;
  cfg.planner_nice = 20;
  EXPECT_THROW(FlightRuntime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg),
               std::invalid_argument);
  cfg.planner_nice = 10;
  cfg.scheduling_calls.leave_realtime = nullptr;
  EXPECT_THROW(FlightRuntime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg),
               std::invalid_argument);
}

/// FreeFlightCost that counts the stage costs evaluated on a real-time thread (as
/// `is_realtime` tells): which threads the planner's rollouts run on, seen from inside them.
struct PolicyCountingCost {
  FreeFlightCost cost;
  bool (*is_realtime)() = &this_thread_is_realtime;
  std::shared_ptr<std::atomic<int>> evaluated = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<std::atomic<int>> on_realtime = std::make_shared<std::atomic<int>>(0);
  [[nodiscard]] double stage(const FreeFlightState& x, const FreeFlightModel::Input& u,
                             double t) const {
    evaluated->fetch_add(1, std::memory_order_relaxed);
    if (is_realtime()) on_realtime->fetch_add(1, std::memory_order_relaxed);
    return cost.stage(x, u, t);
  }
  [[nodiscard]] double terminal(const FreeFlightState& x) const { return cost.terminal(x); }
};

using CountingRuntime = Runtime<FreeFlightModel, PolicyCountingCost, FreeFlightPlant>;
using CountingPlanner = Planner<FreeFlightModel, PolicyCountingCost>;

/// A real-time run of `planner` (2 threads, both under a real-time policy as it comes: the
/// hazard) with `calls`, whose controller gets SCHED_FIFO: the planner's threads must have left
/// it before their first rollout and stay out of it after the run, and the caller must have
/// its own policy back.
void expect_the_planners_threads_leave_real_time(CountingPlanner& planner,
                                                 const PolicyCountingCost& counting,
                                                 const SchedulingCalls& calls) {
  FreeFlightModel model;
  FreeFlightPlant plant;
  ModeMachine<FreeFlightState> modes;
  CountingRuntime::CostForMode cost_for_mode = [&](Mode, double, const FreeFlightState&) {
    return counting;  // the copies share the counters
  };
  int realtime_workers = 0;
  planner.solver().for_each_thread([&](int w) {
    if (w > 0 && counting.is_realtime()) ++realtime_workers;  // w == 0: this thread
  });
  ASSERT_EQ(realtime_workers, 1) << "the solver's worker should start real-time";
  RuntimeConfig cfg;
  cfg.duration = 0.3;
  cfg.scheduling_calls = calls;
  CountingRuntime runtime(planner, plant, model.controller(), modes, cost_for_mode, cfg);
  const RunSummary s = runtime.run_realtime();
  EXPECT_EQ(s.scheduling, "controller SCHED_FIFO 50");
  EXPECT_GT(s.plans, 0);
  EXPECT_GT(counting.evaluated->load(), 0);
  EXPECT_EQ(counting.on_realtime->load(), 0) << "rollouts ran on a real-time planner thread";
  planner.solver().for_each_thread([&](int w) {
    if (w > 0) {
      EXPECT_FALSE(counting.is_realtime()) << "worker " << w;
    }
  });
  EXPECT_FALSE(counting.is_realtime());  // and the caller's policy is as it was
}

// A SCHED_FIFO controller starts the planner thread, which would inherit its policy (as would
// workers a solver started on a real-time thread): then the planner ran ahead of every other
// process until the kernel's real-time throttling stopped it for the rest of each second. The
// planner's threads must leave real-time scheduling, whoever made them. With the system's
// calls, which needs a process allowed SCHED_FIFO (CAP_SYS_NICE or an RLIMIT_RTPRIO
// allowance): elsewhere it skips, and the test below checks the runtime's part with stand-ins.
TEST(Runtime, ThePlannersThreadsNeverRunUnderTheControllersRealTimePolicy) {
  PolicyCountingCost counting{FreeFlightCost(Eigen::Vector3d(1.0, 0.0, 0.0),
                                             Eigen::Matrix3d::Identity())};
  SolverConfig two = planner_config();
  two.threads = 2;
  // The solver made on a real-time thread: its worker inherits SCHED_FIFO.
  std::optional<CountingPlanner> planner;
  bool made_realtime = false;
  std::thread maker([&] {
    RealtimeThread realtime(50);
    made_realtime = realtime.active();
    planner.emplace(FreeFlightModel{}, counting, two);
  });
  maker.join();
  if (!made_realtime) {
    GTEST_SKIP() << "this process may not use SCHED_FIFO: the system's part is not checked "
                    "(ThePlannersThreadsLeaveTheControllersRealTimePolicyWithStandIns checks "
                    "the runtime's)";
  }
  expect_the_planners_threads_leave_real_time(*planner, counting, SchedulingCalls{});
}

// Stand-ins for the system's scheduling calls that keep each thread's policy in a thread-local
// variable, SCHED_FIFO always granted. A thread never told its policy runs under the one that
// `inherit_fifo` says, as a thread started by a real-time thread is real-time too.
namespace stand_in {
enum class Policy { inherited, normal, fifo };
thread_local Policy policy = Policy::inherited;
std::atomic<bool> inherit_fifo{false};
std::atomic<int> entered{0}, restored{0};
bool is_realtime() {
  return policy == Policy::fifo || (policy == Policy::inherited && inherit_fifo.load());
}
bool enter_realtime(int, ThreadPolicy& previous, std::string&) {
  previous.policy = is_realtime() ? 1 : 0;
  policy = Policy::fifo;
  ++entered;
  return true;
}
void restore(const ThreadPolicy& previous) {
  policy = previous.policy == 1 ? Policy::fifo : Policy::normal;
  ++restored;
}
bool leave_realtime() {
  policy = Policy::normal;
  return true;
}
int nice() { return 0; }
bool lower_to_nice(int) { return true; }
SchedulingCalls calls() {
  SchedulingCalls c;
  c.enter_realtime = &enter_realtime;
  c.restore = &restore;
  c.leave_realtime = &leave_realtime;
  c.nice = &nice;
  c.lower_to_nice = &lower_to_nice;
  return c;
}
}  // namespace stand_in

// The same with the stand-ins, whatever the process may do: the controller asks for SCHED_FIFO
// and gets its policy back, and the planner thread and the solver's worker (real-time from the
// start) leave it before they roll out.
TEST(Runtime, ThePlannersThreadsLeaveTheControllersRealTimePolicyWithStandIns) {
  PolicyCountingCost counting{FreeFlightCost(Eigen::Vector3d(1.0, 0.0, 0.0),
                                             Eigen::Matrix3d::Identity()),
                              &stand_in::is_realtime};
  SolverConfig two = planner_config();
  two.threads = 2;
  stand_in::policy = stand_in::Policy::normal;  // this thread, the controller
  stand_in::inherit_fifo = true;                // the other threads: real-time as they start
  stand_in::entered = 0;
  stand_in::restored = 0;
  {
    CountingPlanner planner(FreeFlightModel{}, counting, two);
    expect_the_planners_threads_leave_real_time(planner, counting, stand_in::calls());
  }
  stand_in::inherit_fifo = false;
  EXPECT_EQ(stand_in::entered.load(), 1);   // the controller, once
  EXPECT_EQ(stand_in::restored.load(), 1);  // and put back
}

// Scheduling::automatic where SCHED_FIFO is refused (a stand-in that refuses it, whatever the
// process may do): the planner thread and the solver's worker lower themselves by planner_nice
// from the controller's nice value, none leaves a real-time policy, and the summary says why.
namespace refusing {
std::atomic<int> lowered{0}, left{0}, lowered_to{-1};
bool enter_realtime(int, ThreadPolicy&, std::string& why) {
  why = "refused by the test";
  return false;
}
void restore(const ThreadPolicy&) { ADD_FAILURE() << "restored a policy never changed"; }
bool leave_realtime() {
  ++left;
  return true;
}
int nice() { return 3; }
bool lower_to_nice(int nice) {
  lowered_to = nice;
  ++lowered;
  return true;
}
}  // namespace refusing

TEST(Runtime, AutomaticSchedulingLowersThePlannersThreadsWhenSchedFifoIsRefused) {
  refusing::lowered = 0;
  refusing::left = 0;
  refusing::lowered_to = -1;
  Fixture f;
  SolverConfig two = planner_config();
  two.threads = 2;
  Planner<FreeFlightModel, FreeFlightCost> planner(f.model, FreeFlightCost{}, two);
  RuntimeConfig cfg;
  cfg.duration = 0.1;
  cfg.scheduling = Scheduling::automatic;
  cfg.scheduling_calls.enter_realtime = &refusing::enter_realtime;
  cfg.scheduling_calls.restore = &refusing::restore;
  cfg.scheduling_calls.leave_realtime = &refusing::leave_realtime;
  cfg.scheduling_calls.nice = &refusing::nice;
  cfg.scheduling_calls.lower_to_nice = &refusing::lower_to_nice;
  FlightRuntime runtime(planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  const std::string got = runtime.run_realtime().scheduling;
  EXPECT_EQ(got.rfind("planner threads at nice +10 (SCHED_FIFO: refused by the test)", 0), 0u)
      << got;
  EXPECT_EQ(refusing::lowered.load(), 2);  // the planner thread and the worker
  EXPECT_EQ(refusing::lowered_to.load(), 13);
  EXPECT_EQ(refusing::left.load(), 0);
}

TEST(Runtime, LeavingRealTimeSchedulingRestoresTheNormalPolicy) {
  EXPECT_TRUE(leave_realtime_scheduling());  // not real-time: nothing to do
  EXPECT_FALSE(this_thread_is_realtime());
  std::string refused;  // why SCHED_FIFO was refused, if it was
  std::thread t([&] {
    RealtimeThread realtime(10);
    if (!realtime.active()) {
      refused = realtime.why();
      return;
    }
    EXPECT_TRUE(this_thread_is_realtime());
    std::thread child([] { EXPECT_TRUE(this_thread_is_realtime()); });  // inherited
    child.join();
    EXPECT_TRUE(leave_realtime_scheduling());
    EXPECT_FALSE(this_thread_is_realtime());
  });
  t.join();
  if (!refused.empty()) {
    GTEST_SKIP() << "this process may not use SCHED_FIFO (" << refused
                 << "): leaving it is not checked";
  }
}

/// FreeFlightCost that throws from its stage cost, or returns NaN, when asked to: a cost that
/// breaks on the planner's thread.
struct FaultyCost {
  enum class Fault { none, throws, nan };
  FreeFlightCost cost;
  Fault fault = Fault::none;
  [[nodiscard]] double stage(const FreeFlightState& x, const FreeFlightModel::Input& u,
                             double t) const {
    if (fault == Fault::throws) throw std::runtime_error("the cost broke");
    if (fault == Fault::nan) return std::numeric_limits<double>::quiet_NaN();
    return cost.stage(x, u, t);
  }
  [[nodiscard]] double terminal(const FreeFlightState& x) const { return cost.terminal(x); }
};

using FaultyRuntime = Runtime<FreeFlightModel, FaultyCost, FreeFlightPlant>;

struct FaultyFixture {
  FreeFlightModel model;
  FreeFlightPlant plant;
  Planner<FreeFlightModel, FaultyCost> planner{model, FaultyCost{}, planner_config()};
  ModeMachine<FreeFlightState> modes;
  /// The fault of the cost the planner gets at time t.
  std::function<FaultyCost::Fault(double)> fault_at = [](double) { return FaultyCost::Fault::none; };
  FaultyRuntime::CostForMode cost_for_mode = [this](Mode, double t, const FreeFlightState&) {
    return FaultyCost{FreeFlightCost(Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Matrix3d::Identity()),
                      fault_at(t)};
  };
};

TEST(Runtime, ACostThatThrowsOnThePlannerThreadReachesTheCaller) {
  FaultyFixture f;
  f.fault_at = [](double) { return FaultyCost::Fault::throws; };
  RuntimeConfig cfg;
  cfg.duration = 30.0;  // stopped long before by the exception
  FaultyRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  int ticks = 0;
  runtime.on_tick = [&](const TickRecord<FreeFlightState>&) { ++ticks; };
  try {
    runtime.run_realtime();
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "the cost broke");
  }
  EXPECT_TRUE(f.plant.body().all_finite());
  // The same runtime and planner run again once the cost is fixed.
  f.fault_at = [](double) { return FaultyCost::Fault::none; };
  cfg.duration = 0.1;
  FaultyRuntime again(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  EXPECT_NO_THROW(again.run_realtime());
  // And on the simulated clock the exception reaches the caller too.
  f.fault_at = [](double) { return FaultyCost::Fault::throws; };
  EXPECT_THROW(runtime.simulate(), std::runtime_error);
}

TEST(Runtime, AnOnTickThatThrowsStopsTheRealTimeRunAndReachesTheCaller) {
  Fixture f;
  RuntimeConfig cfg;
  cfg.duration = 30.0;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  int ticks = 0;
  runtime.on_tick = [&](const TickRecord<FreeFlightState>& r) {
    if (++ticks == 10) throw std::logic_error("on_tick at " + std::to_string(r.time));
  };
  EXPECT_THROW(runtime.run_realtime(), std::logic_error);
  EXPECT_EQ(ticks, 10);
  EXPECT_TRUE(f.plant.body().all_finite());
  runtime.on_tick = nullptr;
  EXPECT_NO_THROW(runtime.simulate());  // the planner thread was joined; the runtime is usable
}

TEST(Runtime, PlansWithANonFiniteCostAreRejectedAndNeverReleased) {
  FaultyFixture f;
  // Plans started in [0.3, 0.7) s see a cost that is NaN for every rollout.
  f.fault_at = [](double t) {
    return t >= 0.3 && t < 0.7 ? FaultyCost::Fault::nan : FaultyCost::Fault::none;
  };
  RuntimeConfig cfg;
  cfg.duration = 1.5;
  FaultyRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  std::vector<PlanRecord> plans;
  std::vector<ReleaseRecord> releases;
  runtime.on_plan = [&](const PlanRecord& p) { plans.push_back(p); };
  runtime.on_release = [&](const ReleaseRecord& r) { releases.push_back(r); };
  const RunSummary s = runtime.simulate();
  EXPECT_GT(s.rejected, 0);
  EXPECT_GT(s.released, 5);
  std::set<std::uint64_t> rejected;
  for (const auto& p : plans) {
    if (p.outcome == PlanOutcome::rejected) {
      rejected.insert(p.sequence);
      EXPECT_FALSE(std::isfinite(p.cost));
    }
    if (p.outcome == PlanOutcome::released) {
      EXPECT_TRUE(std::isfinite(p.cost));
    }
  }
  EXPECT_EQ(rejected.size(), static_cast<std::size_t>(s.rejected));
  for (const auto& r : releases) EXPECT_EQ(rejected.count(r.sequence), 0u) << r.sequence;
  EXPECT_TRUE(f.plant.body().all_finite());
  // The plans after the fault are continuous with what ran meanwhile.
  EXPECT_LT(s.max_position_jump, 1e-9);
}

TEST(Runtime, RejectsALatencyBeyondThePlannersHorizonAndAnOverflowingDuration) {
  Fixture f;  // horizon 40 x 15 ms = 0.6 s
  RuntimeConfig cfg;
  cfg.fixed_latency = 5.0;
  try {
    FlightRuntime r(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fixed_latency = 5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("horizon of 0.6 s"), std::string::npos) << e.what();
  }
  cfg.fixed_latency = 0.3;  // 1.25 x 0.3 + 0.2 = 0.575 s: fits
  EXPECT_NO_THROW(FlightRuntime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg));
  cfg = {};
  cfg.duration = 1e17;
  try {
    FlightRuntime r(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("duration = 1e+17"), std::string::npos) << e.what();
  }
}


/// The body's height error after `seconds` of hovering at the origin (the goal) in approach
/// mode, with a plant of `plant_mass` and the model's 4.4 kg; `gain` for the integral weight
/// estimate, `bandwidth` for the momentum observer.
double hover_height_error(double plant_mass, double gain, double seconds, double bandwidth = 0.0) {
  Fixture f;
  f.goal.setZero();
  RigidBodyParams heavier;
  heavier.mass = plant_mass;
  FreeFlightPlant plant(heavier);
  RuntimeConfig cfg;
  cfg.duration = seconds;
  cfg.weight_estimation_gain = gain;
  cfg.weight_observer_bandwidth = bandwidth;
  cfg.weight_estimation_limit = 10.0;
  FlightRuntime runtime(f.planner, plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  runtime.simulate();
  return plant.body().position.z();
}

TEST(Runtime, WeightEstimationTakesOutTheOffsetOfAnUnmodelledMass) {
  // 0.4 kg the model does not know: about 3.9 N, which the 15 N/m stiffness alone would turn
  // into tens of centimetres; the planner's replanning alone does not remove it either.
  const double without = hover_height_error(4.8, 0.0, 6.0);
  const double with = hover_height_error(4.8, 8.0, 6.0);
  EXPECT_LT(without, -0.05);
  EXPECT_LT(std::abs(with), 0.3 * std::abs(without));
  // With the exact mass it has nothing to correct: the run is as without it, to a millimetre.
  EXPECT_NEAR(hover_height_error(4.4, 8.0, 3.0), hover_height_error(4.4, 0.0, 3.0), 1e-3);
  RuntimeConfig bad;
  bad.weight_estimation_gain = -1.0;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(Runtime, WeightObserverTakesOutTheOffsetFasterThanTheIntegral) {
  // The same 0.4 kg; after 1.5 s the observer (1 / K_o = 0.25 s) has taken out most of the
  // offset, the integral (held under D_v K_v / m by stability) much less of it.
  const double without = hover_height_error(4.8, 0.0, 1.5);
  const double integral = hover_height_error(4.8, 8.0, 1.5);
  const double observer = hover_height_error(4.8, 0.0, 1.5, 4.0);
  EXPECT_LT(without, -0.03);
  EXPECT_LT(std::abs(observer), 0.5 * std::abs(integral));
  EXPECT_LT(std::abs(observer), 0.3 * std::abs(without));
  // And it holds: no drift or oscillation after a longer hover.
  EXPECT_LT(std::abs(hover_height_error(4.8, 0.0, 6.0, 4.0)), 0.3 * std::abs(without));
  // A lighter plant floats, and the observer brings it down as well.
  EXPECT_LT(std::abs(hover_height_error(4.0, 0.0, 3.0, 4.0)),
            0.3 * std::abs(hover_height_error(4.0, 0.0, 3.0)));
  // With the exact mass it has nothing to correct: the run is as without it, to a millimetre.
  EXPECT_NEAR(hover_height_error(4.4, 0.0, 3.0, 4.0), hover_height_error(4.4, 0.0, 3.0), 1e-3);
  RuntimeConfig both;
  both.weight_estimation_gain = 8.0;
  both.weight_observer_bandwidth = 4.0;
  try {
    both.validate();
    ADD_FAILURE() << "both weight estimates at once must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("weight_observer_bandwidth"), std::string::npos)
        << e.what();
  }
}

/// The RMS of the estimate's position error over a hover, for the given filter.
double estimate_position_rms(double time_constant) {
  Fixture f;
  f.goal.setZero();
  RuntimeConfig cfg;
  cfg.duration = 2.0;
  cfg.position_noise = 0.01;
  cfg.attitude_noise = 0.02;
  cfg.estimate_filter_time_constant = time_constant;
  FlightRuntime runtime(f.planner, f.plant, f.model.controller(), f.modes, f.cost_for_mode, cfg);
  double sum = 0.0;
  int n = 0;
  runtime.on_tick = [&](const TickRecord<FreeFlightState>& r) {
    sum += (r.estimate.body.position - f.plant.body().position).squaredNorm();
    ++n;
  };
  runtime.simulate();
  return std::sqrt(sum / n);
}

TEST(Runtime, EstimateFilterReducesTheNoiseTheControllerSees) {
  const double raw = estimate_position_rms(0.0);
  const double filtered = estimate_position_rms(0.02);
  EXPECT_NEAR(raw, 0.01 * std::sqrt(3.0), 0.003);  // white noise of 1 cm per axis
  EXPECT_LT(filtered, 0.5 * raw);
  RuntimeConfig bad;
  bad.estimate_filter_time_constant = std::nan("");
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(Planner, EditModelTakesEffectAtTheNextPlan) {
  const FreeFlightModel model;
  const FreeFlightCost cost(Eigen::Vector3d(1.0, 0.0, 0.0), Eigen::Matrix3d::Identity());
  Planner<FreeFlightModel, FreeFlightCost> plain{model, cost, planner_config()};
  Planner<FreeFlightModel, FreeFlightCost> same{model, cost, planner_config()};
  Planner<FreeFlightModel, FreeFlightCost> stiffer{model, cost, planner_config()};
  FreeFlightParams stiff;
  stiff.impedance.stiffness *= 4.0;  // tracks the reference closer: other rollouts
  same.edit_model([](FreeFlightModel& m) { m = FreeFlightModel(FreeFlightParams{}); });
  stiffer.edit_model([stiff](FreeFlightModel& m) { m = FreeFlightModel(stiff); });
  const FreeFlightState x0 = model.state();
  const auto a = plain.plan(x0, 0.0, 0.1);
  const auto b = same.plan(x0, 0.0, 0.1);
  const auto c = stiffer.plan(x0, 0.0, 0.1);
  EXPECT_EQ(a.cost, b.cost);  // an edit to the same model changes nothing
  EXPECT_EQ(a.inputs, b.inputs);
  EXPECT_NE(a.cost, c.cost);
  EXPECT_NE(a.states.back().body.position, c.states.back().body.position);
  // Taken once: the next plan has no edit left to apply. Counted on every copy of the model
  // (one per solver thread): none before the first plan, one each by it, none after.
  Planner<FreeFlightModel, FreeFlightCost> counted{model, cost, planner_config()};
  int models = 0;
  counted.solver().for_each_thread([&](int) { ++models; });
  int edits = 0;
  counted.edit_model([&edits](FreeFlightModel&) { ++edits; });
  EXPECT_EQ(edits, 0);  // applied by plan(), not when queued
  const auto first = counted.plan(x0, 0.0, 0.1);
  EXPECT_EQ(edits, models);
  const auto d = counted.plan(x0, 0.1, 0.2);
  EXPECT_EQ(edits, models) << "the edit was applied again by a later plan";
  EXPECT_TRUE(std::isfinite(first.cost));
  EXPECT_TRUE(std::isfinite(d.cost));
}

}  // namespace
}  // namespace amppi::runtime
