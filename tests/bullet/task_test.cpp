// The task layer (include/amppi/tasks): the door and valve tasks derive their start and
// waypoints from the object's geometry, follow their settings, refuse bad settings naming the
// field, judge a run by criteria that say why, and run end to end through run_task.
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "amppi/tasks/door_task.hpp"
#include "amppi/tasks/task_defaults.hpp"
#include "amppi/tasks/valve_task.hpp"

namespace amppi {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(DoorTask, StartAndWaypointsFollowTheDoorsGeometry) {
  // The start puts the hook start_distance in front of the gap's top, whatever the door.
  for (const auto side : {DoorParams::HingeSide::right, DoorParams::HingeSide::left}) {
    DoorWorldParams w;
    w.object.hinge_side = side;
    w.object.width = 0.7;
    w.object.handle_height = 0.5;
    w.object.heading = 1.0;
    w.object.hinge_position = Eigen::Vector3d(1.0, -2.0, 0.4);
    w.object.distance_reference = DoorParams::DistanceReference::gap;  // as the task sets it
    DoorTaskSettings s;
    const DoorTask door = make_door_task(w, s);
    DoorWorld world(w);
    const Eigen::Vector3d normal = world.object().normal();
    const Eigen::Vector3d gap_top = world.object().handle_top() -
                                    w.object.gap_offset() * normal +
                                    s.hook_above_handle * Eigen::Vector3d::UnitZ();
    const InteractionState& x = door.task.start;
    const Eigen::Vector3d hook = x.body.position + x.body.attitude * w.geometry.end_effector();
    EXPECT_LT((hook - (gap_top + s.start_distance * normal)).norm(), 1e-12);
    // Facing the door: the rod points into it.
    EXPECT_NEAR(x.body.attitude.col(0).dot(-normal), 1.0, 1e-12);
    EXPECT_EQ(door.task.world.object.distance_reference, DoorParams::DistanceReference::gap);
    EXPECT_DOUBLE_EQ(door.reference, w.object.max_angle);
    EXPECT_NEAR(door.success_angle, w.object.max_angle - 5.0 * kDeg, 1e-12);
  }
}

TEST(DoorTask, SettingsReachTheCostTerms) {
  DoorTaskSettings s;
  s.q_o = 70.0;
  s.contact_margin = 0.004;
  s.q_pull = 0.0;
  s.distance_reference = DoorParams::DistanceReference::bar_axis;
  DoorTask door = make_door_task(DoorWorldParams{}, s);
  const DoorCost c = door.task.cost_for_mode(runtime::Mode::interaction, 5.0, door.task.start);
  EXPECT_EQ(c.term<ObjectCost>().weight, 70.0);
  EXPECT_EQ(c.term<ObjectCost>().shape, ObjectCost::Shape::absolute);
  EXPECT_EQ(c.term<UnwantedContactCost>().weight, 100.0);
  EXPECT_EQ(c.term<UnwantedContactCost>().margin, 0.004);
  EXPECT_EQ(c.term<PullCost>().weight, 0.0);
  EXPECT_EQ(c.term<DistanceCost>().threshold, 0.03);  // Table II's d_min to the bar's axis
  EXPECT_EQ(c.term<TiltCost>().weight, 50.0);
  // Approach: the free-flight cost, the hook drawn to the first waypoint.
  const DoorCost a = door.task.cost_for_mode(runtime::Mode::approach, 0.0, door.task.start);
  EXPECT_EQ(a.term<PoseCost>().position_weight, 20.0);
  ASSERT_TRUE(a.term<DistanceCost>().point.has_value());
  EXPECT_EQ(a.term<DistanceCost>().threshold, 0.0);
}

TEST(DoorTask, BadSettingsNameTheField) {
  DoorTaskSettings s;
  s.q_o = -1.0;
  EXPECT_NE(message_of([&] { make_door_task(DoorWorldParams{}, s); }).find("q_o"),
            std::string::npos);
  s = {};
  s.pull_band = 0.0;
  EXPECT_NE(message_of([&] { make_door_task(DoorWorldParams{}, s); }).find("pull_band"),
            std::string::npos);
  s = {};
  s.reference = 2.0;  // past the default door's 90 deg stop
  EXPECT_NE(message_of([&] { make_door_task(DoorWorldParams{}, s); }).find("reference"),
            std::string::npos);
  DoorWorldParams w;
  w.object.width = -1.0;
  EXPECT_NE(message_of([&] { make_door_task(w); }).find("width"), std::string::npos);
}

TEST(DoorTask, ResistanceMarginStiffensThePlannersHingeNotThePlants) {
  DoorWorldParams w;
  w.object.hinge_friction = 0.8;
  w.object.hinge_damping = 0.4;
  DoorTaskSettings s;
  const DoorTask exact = make_door_task(w, s);
  EXPECT_EQ(exact.task.world.object.hinge_friction, 0.8);
  EXPECT_FALSE(exact.task.plant.has_value());  // the plant is the model
  s.resistance_margin = 0.5;
  const DoorTask robust = make_door_task(w, s);
  EXPECT_DOUBLE_EQ(robust.task.world.object.hinge_friction, 1.2);
  EXPECT_DOUBLE_EQ(robust.task.world.object.hinge_damping, 0.6);
  ASSERT_TRUE(robust.task.plant.has_value());
  EXPECT_EQ(robust.task.plant->object.hinge_friction, 0.8);
  EXPECT_EQ(robust.task.plant->object.hinge_damping, 0.4);
  // A plant of its own keeps its values too.
  DoorWorldParams plant = w;
  plant.object.hinge_friction = 1.0;
  const DoorTask mismatched = make_door_task(w, s, plant);
  EXPECT_EQ(mismatched.task.plant->object.hinge_friction, 1.0);
  EXPECT_DOUBLE_EQ(mismatched.task.world.object.hinge_friction, 1.2);
  s.resistance_margin = -0.1;
  EXPECT_NE(message_of([&] { make_door_task(w, s); }).find("resistance_margin"),
            std::string::npos);
}

TEST(DoorTask, LinearGainsAreSetOnTheModelAndThePlant) {
  DoorWorldParams w;  // Table I: K_v = blkdiag(15 I, 60 I), D_v = blkdiag(5 I, 15 I)
  const DoorTask door = make_door_task(w);
  const ImpedanceParams& g = door.task.world.impedance;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(g.stiffness(i, i), 30.0);
    EXPECT_EQ(g.damping(i, i), 7.1);
    EXPECT_EQ(g.stiffness(3 + i, 3 + i), 60.0);  // the angular blocks stay Table I's
    EXPECT_EQ(g.damping(3 + i, 3 + i), 15.0);
  }
  EXPECT_EQ((g.stiffness.topLeftCorner<3, 3>().sum()), 90.0);  // nothing off the diagonal
  DoorWorldParams plant = w;
  plant.body.mass = 5.0;
  const DoorTask mismatched = make_door_task(w, {}, plant);
  EXPECT_EQ(mismatched.task.plant->impedance.stiffness, g.stiffness);
  EXPECT_EQ(mismatched.task.plant->impedance.damping, g.damping);
  // Empty: the world's own gains.
  DoorTaskSettings own;
  own.linear_stiffness.reset();
  own.linear_damping.reset();
  const DoorTask table_one = make_door_task(w, own);
  EXPECT_EQ(table_one.task.world.impedance.stiffness, w.impedance.stiffness);
  EXPECT_EQ(table_one.task.world.impedance.damping, w.impedance.damping);
  DoorTaskSettings bad;
  bad.linear_stiffness = 0.0;
  EXPECT_NE(message_of([&] { make_door_task(w, bad); }).find("linear_stiffness"),
            std::string::npos);
  bad = {};
  bad.linear_damping = -1.0;
  EXPECT_NE(message_of([&] { make_door_task(w, bad); }).find("linear_damping"),
            std::string::npos);
}

/// A hook 8 cm from a vertical axis through the origin, pushing 5 N along +y against a still
/// object whose o increases turning about +z.
InteractionState held_by_hook(double force = 5.0) {
  InteractionState x;
  x.object_point = Eigen::Vector3d(0.1, 0.0, 1.0);
  x.object_motion = Eigen::Vector3d(0.0, 0.1, 0.0);  // d r_o / d o: +z turns increase o
  x.end_effector = Eigen::Vector3d(0.08, 0.0, 1.0);
  x.hook_force = Eigen::Vector3d(0.0, force, 0.0);
  x.hook_contact = true;
  x.object_angle = 1.0;
  return x;
}

TEST(ResistanceEstimator, HookTorqueIsSignedByTheObjectsSense) {
  const Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  InteractionState x = held_by_hook();
  EXPECT_DOUBLE_EQ(ResistanceEstimator::hook_torque(x, axis), 0.4);  // 0.08 m x 5 N
  x.object_motion = -x.object_motion;  // o now increases turning about -z
  EXPECT_DOUBLE_EQ(ResistanceEstimator::hook_torque(x, axis), -0.4);
  x.object_motion.setZero();
  EXPECT_EQ(ResistanceEstimator::hook_torque(x, axis), 0.0);
}

TEST(ResistanceEstimator, RaisesTheFrictionOnlyOnHeldTorqueAboveIt) {
  const double dt = 0.004;
  const auto hold = [&](ResistanceEstimator& e, const InteractionState& x, double o_star,
                        double seconds) {
    std::optional<double> out;
    for (int i = 0; i < static_cast<int>(std::lround(seconds / dt)); ++i) {
      if (const auto f = e.observe(x, o_star, dt)) out = f;
    }
    return out;
  };
  const std::pair<double, double> free{-1e9, 1e9};
  ResistanceEstimator weak(Eigen::Vector3d::Zero(), 0.2, free);
  const auto raised = hold(weak, held_by_hook(), 6.0, 0.31);
  ASSERT_TRUE(raised.has_value());
  EXPECT_NEAR(*raised, 0.44, 1e-9);  // the 0.4 N m held, 10 % above
  EXPECT_EQ(weak.raises(), 1);
  EXPECT_FALSE(hold(weak, held_by_hook(), 6.0, 1.0).has_value());  // 0.4 < 0.44: no news
  // Within the tolerance of the model's friction: the model is taken as right.
  ResistanceEstimator near(Eigen::Vector3d::Zero(), 0.38, free);
  EXPECT_FALSE(hold(near, held_by_hook(), 6.0, 1.0).has_value());
  // No evidence: the object turning, another contact, a push away from o*, a joint limit,
  // the hook off the object, or too short a hold.
  InteractionState turning = held_by_hook();
  turning.object_rate = 0.1;
  InteractionState touching = held_by_hook();
  touching.unwanted_contact = true;
  InteractionState free_hook = held_by_hook();
  free_hook.hook_contact = false;
  for (const auto& [x, o_star] : {std::pair{turning, 6.0}, std::pair{touching, 6.0},
                                  std::pair{held_by_hook(), 0.0}, std::pair{free_hook, 6.0}}) {
    ResistanceEstimator e(Eigen::Vector3d::Zero(), 0.2, free);
    EXPECT_FALSE(hold(e, x, o_star, 1.0).has_value());
  }
  ResistanceEstimator at_stop(Eigen::Vector3d::Zero(), 0.2, {0.0, 1.01});
  EXPECT_FALSE(hold(at_stop, held_by_hook(), 6.0, 1.0).has_value());
  ResistanceEstimator brief(Eigen::Vector3d::Zero(), 0.2, free);
  EXPECT_FALSE(hold(brief, held_by_hook(), 6.0, 0.2).has_value());
  // A break in the hold starts the window over.
  ResistanceEstimator broken(Eigen::Vector3d::Zero(), 0.2, free);
  EXPECT_FALSE(hold(broken, held_by_hook(), 6.0, 0.2).has_value());
  EXPECT_FALSE(hold(broken, turning, 6.0, 0.01).has_value());
  EXPECT_FALSE(hold(broken, held_by_hook(), 6.0, 0.2).has_value());
}

TEST(ResistanceEstimator, BadSettingsNameTheField) {
  ResistanceEstimateSettings s;
  s.window = 0.0;
  EXPECT_NE(message_of([&] { s.validate(); }).find("window"), std::string::npos);
  s = {};
  s.tolerance = -0.1;
  EXPECT_NE(message_of([&] { ResistanceEstimator(Eigen::Vector3d::Zero(), 0.2, {0, 1}, s); })
                .find("tolerance"),
            std::string::npos);
  EXPECT_NE(message_of([&] { ResistanceEstimator(Eigen::Vector3d::Zero(), -1.0, {0, 1}); })
                .find("friction"),
            std::string::npos);
  ValveTaskSettings valve;
  ASSERT_TRUE(valve.learn_resistance.has_value());  // the valve task learns by default
  valve.learn_resistance->still_rate = 0.0;
  EXPECT_NE(message_of([&] {
              make_valve_task(ValveWorldParams{}, valve,
                              [](double, const InteractionState&) { return 1.0; }, {});
            }).find("still_rate"),
            std::string::npos);
}

TEST(ResistanceEstimator, TasksPassTheirSettingsAndObjectsTheirJoints) {
  EXPECT_FALSE(make_door_task(DoorWorldParams{}).task.learn_resistance.has_value());
  DoorParams door;
  door.hinge_friction = 0.7;
  EXPECT_EQ(joint_friction(door), 0.7);
  set_joint_friction(door, 0.9);
  EXPECT_EQ(door.hinge_friction, 0.9);
  EXPECT_EQ(joint_limits(door).second, door.max_angle);
  EXPECT_EQ(joint_origin(door), door.hinge_position);
  ValveParams valve;
  set_joint_friction(valve, 0.3);
  EXPECT_EQ(joint_friction(valve), 0.3);
  EXPECT_EQ(joint_origin(valve), valve.centre);
  static_assert(LearnableJoint<DoorParams> && LearnableJoint<ValveParams>);
}

TEST(ResistanceEstimator, ARunLearnsWhatThePlantsValveHoldsAndNoMore) {
  // The model's wheel turns at 0.05 N m, the plant's holds 0.4 N m. The valve task learns by
  // default: the hook's push on the still plant valve raises the model's friction, each raise
  // above the last and none above what the plant's joint holds (plus the 10 % tolerance).
  ValveWorldParams model;
  model.object.friction = 0.05;
  ValveWorldParams plant = model;
  plant.object.friction = 0.4;
  runtime::ModeRule<InteractionState> interaction;
  interaction.max_time = 30.0;
  ValveTask task = make_valve_task(
      model, ValveTaskSettings{}, [](double, const InteractionState&) { return 6.0; },
      interaction, plant);
  SolverConfig solver = task_solver_config(4.0, 1.0);
  solver.threads = 2;
  runtime::RuntimeConfig rt = task_runtime_config();
  rt.duration = 6.0;
  const TaskRun run = run_task(task, solver, rt);
  ASSERT_FALSE(run.friction_updates.empty());
  double last = model.object.friction;
  for (const auto& [t, friction] : run.friction_updates) {
    EXPECT_GT(friction, last) << "at t = " << t;
    EXPECT_LE(friction, 1.1 * plant.object.friction + 1e-9) << "at t = " << t;
    last = friction;
  }
  EXPECT_EQ(task.plant->object.friction, 0.4);  // the plant is never edited
}

TEST(DoorTask, CriteriaSayWhyARunFailed) {
  const DoorTask door = make_door_task(DoorWorldParams{});
  TaskRun run;  // nothing happened: the approach never ended
  TaskSample sample;
  sample.state = door.task.start;
  run.samples.push_back(sample);
  const auto criteria = door_criteria(door, run);
  ASSERT_EQ(criteria.size(), 3u);
  EXPECT_FALSE(criteria[0].passed);
  EXPECT_NE(criteria[0].detail.find("never started"), std::string::npos) << criteria[0].detail;
  EXPECT_EQ(criteria[0].name, "door opened to >= 85 deg");
  EXPECT_TRUE(criteria[1].passed);
  const auto empty = door_criteria(door, TaskRun{});
  EXPECT_FALSE(empty[2].passed);
}

TEST(DoorTask, RunsEndToEndThroughRunTask) {
  // A short run on the simulated clock: the approach begins from the derived start, and the
  // run's record has every controller period.
  DoorTask door = make_door_task(DoorWorldParams{});
  SolverConfig solver = task_solver_config(2.0, 3.0);
  solver.iterations = 2;
  runtime::RuntimeConfig rt;
  rt.duration = 0.5;
  int ticks = 0;
  TaskObserver<DoorCost> observer;
  observer.on_tick = [&](const runtime::TickRecord<InteractionState>&, double o_star,
                         const DoorCost&) {
    ++ticks;
    EXPECT_DOUBLE_EQ(o_star, door.reference);
  };
  const TaskRun run = run_task(door.task, solver, rt, false, observer);
  EXPECT_EQ(static_cast<int>(run.samples.size()), ticks);
  EXPECT_GE(ticks, 120);  // 0.5 s at 250 Hz
  EXPECT_FALSE(run.plans.empty());
  EXPECT_EQ(run.samples.back().mode, runtime::Mode::approach);
  EXPECT_LT((run.samples.back().state.body.position - door.task.start.body.position).norm(), 0.2);
}

TEST(ValveTask, StartFollowsTheWheelAndTheReferenceReachesTheCost) {
  ValveWorldParams w;
  w.object.centre = Eigen::Vector3d(0.5, -0.3, 1.2);
  w.object.spokes = 5;
  w.object.rim_radius = 0.15;
  ValveTaskSettings s;
  s.approach_from = ValveTaskSettings::ApproachFrom::above;
  runtime::ModeRule<InteractionState> interaction;
  interaction.max_time = 10.0;
  ValveTask task = make_valve_task(
      w, s, [](double t, const InteractionState&) { return 1.0 + t; }, interaction);
  // From above: the hook starts start_distance over the insertion point, midway hub-rim.
  const InteractionState& x = task.start;
  const Eigen::Vector3d hook = x.body.position + x.body.attitude * w.geometry.end_effector();
  const Eigen::Vector3d offset = hook - w.object.centre;
  EXPECT_NEAR(offset.z(), s.start_distance, 1e-12);
  EXPECT_NEAR(std::hypot(offset.x(), offset.y()), 0.5 * (w.object.hub_radius + 0.15), 1e-12);
  task.cost_for_mode(runtime::Mode::interaction, 3.0, x);  // the interaction begins at 3 s
  const ValveCost c = task.cost_for_mode(runtime::Mode::interaction, 5.0, x);
  EXPECT_DOUBLE_EQ(c.term<ObjectCost>().reference, 3.0);
  EXPECT_DOUBLE_EQ(*task.object_reference, 3.0);
  ASSERT_TRUE(c.term<DistanceCost>().spokes.has_value());
  EXPECT_EQ(c.term<DistanceCost>().spokes->count, 5);
  EXPECT_EQ(c.term<DistanceCost>().spokes->direction, 1);  // o* = 3 ahead of o = 0
  EXPECT_THROW(make_valve_task(w, s, ValveReference{}, interaction), std::invalid_argument);
  // The margin stiffens the planner's joint, not the plant's.
  ValveTaskSettings robust = s;
  robust.resistance_margin = 0.5;
  const ValveTask stiff = make_valve_task(
      w, robust, [](double, const InteractionState&) { return 0.0; }, interaction);
  EXPECT_DOUBLE_EQ(stiff.world.object.friction, 1.5 * w.object.friction);
  EXPECT_DOUBLE_EQ(stiff.world.object.damping, 1.5 * w.object.damping);
  ASSERT_TRUE(stiff.plant.has_value());
  EXPECT_EQ(stiff.plant->object.friction, w.object.friction);
  s.q_v = -1.0;
  EXPECT_NE(message_of([&] {
              make_valve_task(w, s, [](double, const InteractionState&) { return 0.0; },
                              interaction);
            }).find("q_v"),
            std::string::npos);
}

TEST(Tasks, SettingsTheRunCannotUseAreRefusedNamingTheField) {
  // A NaN free-flight weight made every rollout's cost NaN and every plan rejected.
  DoorTaskSettings door;
  door.free_flight.q_pos = std::nan("");
  EXPECT_NE(message_of([&] { make_door_task(DoorWorldParams{}, door); })
                .find("FreeFlightWeights: q_pos = nan"),
            std::string::npos);
  ValveTaskSettings valve;
  valve.free_flight.terminal = -1.0;
  EXPECT_NE(message_of([&] { make_valve_task(ValveWorldParams{}, valve, [](double, const InteractionState&) { return 0.0; }, {}); })
                .find("FreeFlightWeights: terminal = -1"),
            std::string::npos);
  // The insertion point lies inside the wheel and near its plane.
  ValveTaskSettings outside;
  outside.approach_from = ValveTaskSettings::ApproachFrom::above;
  outside.insert_radius = 5.0;
  EXPECT_NE(message_of([&] { make_valve_task(ValveWorldParams{}, outside, [](double, const InteractionState&) { return 0.0; }, {}); })
                .find("insert_radius = 5 (it should be between the hub and the rim"),
            std::string::npos);
  ValveTaskSettings deep;
  deep.insert_depth = 1e9;
  EXPECT_NE(message_of([&] { make_valve_task(ValveWorldParams{}, deep, [](double, const InteractionState&) { return 0.0; }, {}); })
                .find("insert_depth = 1e+09"),
            std::string::npos);
  // Sizes beyond any body the worlds are meant for.
  DoorWorldParams huge;
  huge.object.width = 1e300;
  EXPECT_NE(message_of([&] { make_door_task(huge, DoorTaskSettings{}); })
                .find("DoorParams: width = 1e+300 (it should be > 0 and at most 100 m)"),
            std::string::npos);
  ValveWorldParams far;
  far.object.centre = Eigen::Vector3d(1e9, 0.0, 1.0);
  EXPECT_NE(message_of([&] { far.validate(); }).find("ValveParams: centre"), std::string::npos);
}

TEST(ResistanceEstimator, LimitsMustBeOrderedNumbersOrInfinite) {
  const Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_NO_THROW(ResistanceEstimator(axis, 0.2, {-inf, inf}));
  EXPECT_NO_THROW(ResistanceEstimator(axis, 0.2, {0.0, 1.5}));
  EXPECT_NE(message_of([&] { ResistanceEstimator(axis, 0.2, {1.5, 0.0}); })
                .find("ResistanceEstimator: limits = [1.5, 0]"),
            std::string::npos);
  EXPECT_NE(message_of([&] { ResistanceEstimator(axis, 0.2, {std::nan(""), 1.0}); })
                .find("ResistanceEstimator: limits = [nan, 1]"),
            std::string::npos);
}

TEST(RunTask, AnEmptyCostForModeIsRefusedNamingIt) {
  DoorTask door = make_door_task(DoorWorldParams{});
  door.task.cost_for_mode = nullptr;
  SolverConfig solver = task_solver_config(2.0, 3.0);
  runtime::RuntimeConfig rt;
  rt.duration = 0.1;
  EXPECT_NE(message_of([&] { run_task(door.task, solver, rt); }).find("cost_for_mode is empty"),
            std::string::npos);
}

TEST(RunTask, APlannerStepLongerThanAReleasePeriodIsRefused) {
  DoorTask door = make_door_task(DoorWorldParams{});
  SolverConfig solver = task_solver_config(2.0, 3.0);
  solver.dt = 0.2;  // 10 Hz releases: 0.1 s apart
  runtime::RuntimeConfig rt;
  rt.duration = 0.5;
  EXPECT_NE(message_of([&] { run_task(door.task, solver, rt); })
                .find("planner dt = 0.2 s (it should be at most the release period, 0.1 s)"),
            std::string::npos);
}

TEST(RunTask, AStopRequestEndsTheRunAfterAWholePeriod) {
  // stop_requested is polled after each controller period: the run ends there, every period
  // it ran recorded, and the summary says it was stopped.
  DoorTask door = make_door_task(DoorWorldParams{});
  SolverConfig solver = task_solver_config(2.0, 3.0);
  solver.iterations = 1;
  runtime::RuntimeConfig rt;
  rt.duration = 5.0;
  int polls = 0;
  rt.stop_requested = [&] { return ++polls == 30; };
  const TaskRun run = run_task(door.task, solver, rt);
  EXPECT_TRUE(run.summary.stopped);
  EXPECT_EQ(polls, 30);
  ASSERT_EQ(run.samples.size(), 30u);
  EXPECT_NEAR(run.summary.end_time, 29 * 0.004, 1e-9);
  EXPECT_DOUBLE_EQ(run.samples.back().time, run.summary.end_time);
  // Without a request the same run goes to its duration.
  runtime::RuntimeConfig whole;
  whole.duration = 0.2;
  const TaskRun full = run_task(door.task, solver, whole);
  EXPECT_FALSE(full.summary.stopped);
  EXPECT_NEAR(full.summary.end_time, 0.2, 1e-9);
}

TEST(Safety, TheEnvelopeIsWhereTheSpringsForceIsOneThePlatformCanProduce) {
  ImpedanceParams p = ImpedanceParams::paper();  // K_v linear 15 N/m
  const RigidBodyParams body;                     // 4.4 kg
  EXPECT_EQ(reference_envelope_distance(p, body), std::numeric_limits<double>::infinity());
  p.wrench_limit = fully_actuated_wrench_limit();  // 45, 45, 90 N
  const double weight = body.mass * body.gravity;
  EXPECT_NEAR(reference_envelope_distance(p, body), std::min(45.0, 90.0 - weight) / 15.0, 1e-12);
  p.stiffness.topLeftCorner<3, 3>() = 30.0 * Eigen::Matrix3d::Identity();
  EXPECT_NEAR(reference_envelope_distance(p, body), std::min(45.0, 90.0 - weight) / 30.0, 1e-12);
  (*p.wrench_limit)[2] = weight;  // no margin over the weight: still room to lead
  EXPECT_EQ(reference_envelope_distance(p, body), 0.05);
  EXPECT_EQ(reference_envelope_min_height(0.2, 0.3), 0.5);
}

TEST(Safety, TasksBoundTheWrenchAndKeepTheReferenceInItsEnvelopeInEveryMode) {
  const DoorTask door = make_door_task(DoorWorldParams{});
  ASSERT_TRUE(door.task.world.impedance.wrench_limit.has_value());
  EXPECT_EQ(*door.task.world.impedance.wrench_limit, fully_actuated_wrench_limit());
  const DoorWorldParams& w = door.task.world;
  const double expected = reference_envelope_distance(w.impedance, w.body);
  for (const auto mode : {runtime::Mode::approach, runtime::Mode::interaction,
                          runtime::Mode::retreat}) {
    const DoorCost cost = door.task.cost_for_mode(mode, 0.0, door.task.start);
    const auto& envelope = cost.term<ReferenceEnvelopeCost>();
    EXPECT_EQ(envelope.max_distance, expected);
    EXPECT_EQ(envelope.min_height, w.physics.floor_height + w.geometry.body_height);
    EXPECT_GT(envelope.weight, 0.0);
    EXPECT_EQ(cost.stage_weights[DoorCost::index("envelope")], 1.0) << runtime::to_string(mode);
  }
  DoorTaskSettings unbounded;
  unbounded.safety.wrench_limit.reset();
  EXPECT_FALSE(make_door_task(DoorWorldParams{}, unbounded).task.world.impedance.wrench_limit);
  ValveTaskSettings valve;
  const ValveTask v = make_valve_task(ValveWorldParams{}, valve,
                                      [](double, const InteractionState&) { return 0.0; }, {});
  EXPECT_EQ(*v.world.impedance.wrench_limit, fully_actuated_wrench_limit());
}

TEST(Safety, ContactBeyondTheHooksIsJudged) {
  TaskRun run;
  const auto add = [&run](double t, bool platform, bool rod, bool floor) {
    TaskSample s;
    s.time = t;
    s.state.platform_contact = platform;
    s.state.rod_contact = rod;
    s.state.floor_contact = floor;
    run.samples.push_back(s);
  };
  for (int i = 0; i < 100; ++i) add(0.004 * i, false, i >= 10 && i < 20, false);  // 44 ms graze
  TaskCriterion c = contact_criterion(run, "valve");
  EXPECT_TRUE(c.passed) << c.detail;
  EXPECT_EQ(c.name, "only the hook touched the valve");
  EXPECT_NE(c.detail.find("grazes of the rod (10 periods"), std::string::npos) << c.detail;
  ContactCriterionSettings strict;
  strict.rod_graze_time = 0.01;
  EXPECT_FALSE(contact_criterion(run, "valve", strict).passed);
  run.samples[50].state.floor_contact = true;
  c = contact_criterion(run, "valve");
  EXPECT_FALSE(c.passed);
  EXPECT_NE(c.detail.find("the AM touched the floor (first at t = 0.20 s, 1 periods)"),
            std::string::npos)
      << c.detail;
  run.samples[60].state.platform_contact = true;
  EXPECT_NE(contact_criterion(run, "door").detail.find("the platform touched the door"),
            std::string::npos);
  // A rod that rests on the object for longer than a graze fails.
  TaskRun rest;
  for (int i = 0; i < 300; ++i) {
    TaskSample s;
    s.time = 0.004 * i;
    s.state.rod_contact = i >= 50;
    rest.samples.push_back(s);
  }
  c = contact_criterion(rest, "valve");
  EXPECT_FALSE(c.passed);
  EXPECT_NE(c.detail.find("the rod rested on the valve for 1.00 s from t = 0.20 s"),
            std::string::npos)
      << c.detail;
}

TEST(DoorTask, ANonFiniteMeasureIsAFailureNeverAPass) {
  DoorTask door = make_door_task(DoorWorldParams{});
  door.task.modes.update(door.task.start, 0.0);
  TaskRun run;
  TaskSample sample;
  sample.state = door.task.start;
  sample.state.end_effector = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  run.samples.push_back(sample);
  const auto criteria = door_criteria(door, run);
  ASSERT_EQ(criteria.size(), 3u);
  EXPECT_FALSE(criteria[2].passed) << criteria[2].detail;
}

}  // namespace
}  // namespace amppi
