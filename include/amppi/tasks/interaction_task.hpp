// What an interaction task is (a world, a start, the planner's cost per mode, the mode rules)
// and how one runs: run_task builds the planner's model and the plant from the task, runs the
// planning-and-control runtime of paper §IV-D on the simulated or the wall clock, and records
// every controller period and every plan, for the task's criteria (TaskCriterion).
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "amppi/bullet/interaction_state.hpp"
#include "amppi/bullet/interaction_world.hpp"
#include "amppi/bullet/plant.hpp"
#include "amppi/runtime/runtime.hpp"
#include "amppi/tasks/resistance_estimate.hpp"

namespace amppi {

/// An interaction task on a Bullet world of `Object` (DoorBody, ValveBody or a user's own
/// articulated object): make_door_task and make_valve_task build the paper's two; a user's own
/// is these fields filled in.
template <class Object, class Cost>
struct InteractionTask {
  /// The world of the planner's model.
  using World = InteractionWorld<Object>;
  std::string name;              ///< for messages and logs
  typename World::Params world;  ///< the planner's model (and the plant, unless `plant`)
  InteractionState start;        ///< the plant's initial state (the reference starts on it)
  /// The planner's cost in mode m at time t for the estimate x; called once per controller
  /// period, by the runtime, so it may keep state (a waypoint reached, when the retreat began).
  /// It sets *object_reference to the o* it uses, for the record.
  std::function<Cost(runtime::Mode m, double t, const InteractionState& x)> cost_for_mode;
  runtime::ModeMachine<InteractionState> modes;  ///< when approach, interaction, retreat end
  /// o* as cost_for_mode last set it [rad].
  std::shared_ptr<double> object_reference = std::make_shared<double>(0.0);
  /// The plant's parameters where they differ from the planner's model (model mismatch: a
  /// hinge stiffer than the model's, a heavier AM); empty: the plant is `world`.
  std::optional<typename World::Params> plant;
  /// Learn the object's breakaway from the plant (ResistanceEstimator, in interaction mode):
  /// when the plant's joint holds more torque than the model's friction allows, the planner's
  /// model takes the friction the plant showed; empty: the model stays as given. The object's
  /// parameters must model LearnableJoint.
  std::optional<ResistanceEstimateSettings> learn_resistance;
};

/// One recorded controller period of a task's run.
struct TaskSample {
  double time = 0.0;                             ///< [s]
  runtime::Mode mode = runtime::Mode::approach;  ///< after the period's mode update
  InteractionState state;                        ///< the estimate the controller saw
  ReferenceState reference;                      ///< x_r the controller tracked
  double object_reference = 0.0;                 ///< o* [rad]
  bool disturbed = false;                        ///< a disturbance acted
};

/// What a task's run recorded.
struct TaskRun {
  std::vector<TaskSample> samples;           ///< every controller period
  std::vector<runtime::PlanRecord> plans;    ///< every plan, released or not
  runtime::RunSummary summary;               ///< counts and extremes
  std::vector<runtime::Transition> transitions;  ///< the mode changes
  /// InteractionTask::learn_resistance: when the planner's model took a stiffer joint, and the
  /// friction it took [s, N m].
  std::vector<std::pair<double, double>> friction_updates;
};

/// One success criterion of a task, with why it passed or failed.
struct TaskCriterion {
  std::string name;    ///< what is judged, e.g. "door opened to >= 85 deg"
  bool passed = false;  ///< the verdict
  std::string detail;  ///< the measured value behind the verdict
};

/// Callbacks of run_task, for a log or a progress line; each may be empty.
template <class Cost>
struct TaskObserver {
  /// Every controller period, with o* and the cost the planner had in that period.
  std::function<void(const runtime::TickRecord<InteractionState>&, double object_reference,
                     const Cost& cost)>
      on_tick;
  /// Every plan, when its fate is known.
  std::function<void(const runtime::PlanRecord&)> on_plan;
};

/// Runs `task` to the end of config.duration (or to Mode::done with config.stop_when_done, or
/// config.stop_requested):
/// on the simulated clock, or on the wall clock with a planner thread when `realtime`. The
/// task's cost_for_mode and mode machine keep their state afterwards (the transitions). Throws
/// std::invalid_argument for an empty cost_for_mode or object_reference.
template <class Object, class Cost>
TaskRun run_task(InteractionTask<Object, Cost>& task, const SolverConfig& solver,
                 const runtime::RuntimeConfig& config, bool realtime = false,
                 const TaskObserver<Cost>& observer = {}) {
  using World = InteractionWorld<Object>;
  if (!task.cost_for_mode) {
    throw std::invalid_argument("amppi::run_task: task \"" + task.name +
                                "\": cost_for_mode is empty (it gives the planner's cost in each "
                                "mode)");
  }
  if (!task.object_reference) {
    throw std::invalid_argument("amppi::run_task: task \"" + task.name +
                                "\": object_reference is null");
  }
  World model(task.world);
  BulletPlant<Object> plant(task.plant.value_or(task.world), task.start);
  // The cost of the current period, for the observer (cost_for_mode may be stateful, so it is
  // called once per period, by the runtime).
  Cost current_cost = task.cost_for_mode(runtime::Mode::approach, 0.0, task.start);
  runtime::Planner<World, Cost> planner(model, current_cost, solver);
  TaskRun run;
  // learn_resistance: the model's joint friction from what the plant's joint held.
  std::optional<ResistanceEstimator> learner;
  typename World::Params learnt = task.world;
  if (task.learn_resistance) {
    if constexpr (LearnableJoint<typename Object::Params>) {
      learner.emplace(joint_origin(learnt.object), joint_friction(learnt.object),
                      joint_limits(learnt.object), *task.learn_resistance);
    } else {
      throw std::invalid_argument("amppi::run_task: learn_resistance needs joint_friction, "
                                  "set_joint_friction, joint_origin and joint_limits for the "
                                  "object's parameters (LearnableJoint)");
    }
  }
  std::optional<double> last_tick;
  runtime::Runtime<World, Cost, BulletPlant<Object>> loop(
      planner, plant, model.controller(), task.modes,
      [&](runtime::Mode m, double t, const InteractionState& x) {
        current_cost = task.cost_for_mode(m, t, x);
        const double dt = last_tick ? t - *last_tick : 0.0;
        last_tick = t;
        if (learner && m == runtime::Mode::interaction) {
          if (const auto friction = learner->observe(x, *task.object_reference, dt)) {
            if constexpr (LearnableJoint<typename Object::Params>) {
              set_joint_friction(learnt.object, *friction);
              planner.edit_model([params = learnt](World& w) { w = World(params); });
              run.friction_updates.emplace_back(t, *friction);
            }
          }
        }
        return current_cost;
      },
      config);
  loop.on_tick = [&](const runtime::TickRecord<InteractionState>& r) {
    const double o_star = *task.object_reference;
    run.samples.push_back({r.time, r.mode, r.estimate, r.reference, o_star, r.disturbed});
    if (observer.on_tick) observer.on_tick(r, o_star, current_cost);
  };
  loop.on_plan = [&](const runtime::PlanRecord& p) {
    run.plans.push_back(p);
    if (observer.on_plan) observer.on_plan(p);
  };
  run.summary = realtime ? loop.run_realtime() : loop.simulate();
  run.transitions = task.modes.transitions();
  return run;
}

}  // namespace amppi
