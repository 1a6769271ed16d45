// The valve examples' configuration of the valve task (amppi/tasks/valve_task.hpp), shared by
// the valve and valve_disturbance examples (section V-B): every setting make_valve_task takes
// has its key here, with ValveTaskSettings' defaults; the reference o*(t, x) and the
// interaction's end are the example's.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "amppi/bullet/valve.hpp"
#include "amppi/costs/interaction.hpp"
#include "amppi/tasks/valve_task.hpp"
#include "config.hpp"
#include "experiment.hpp"

namespace amppi::examples {

/// A valve task and its geometry for the plots and the replay viewer.
struct ValveScenario {
  ValveTask task;        ///< what run_experiment runs
  nlohmann::json meta;   ///< NAME_meta.json's geometry
  ContactCriterionSettings contact;  ///< how "only the hook touched the valve" judges
};

/// Builds the valve task from `c`; `interaction` is the interaction mode's rule (its end).
inline ValveScenario make_valve_scenario(Config& c, const std::string& name,
                                         ValveReference reference,
                                         runtime::ModeRule<InteractionState> interaction) {
  ValveWorldParams w;
  w.object.centre = c.get_vector3("valve.centre", w.object.centre);
  w.object.heading = c.get<double>("valve.heading", w.object.heading);
  // Smaller than ValveParams' default: the paper's valve has "small friction", and with
  // Q_f = 1 a valve that needs 3 N to turn costs the planner more than turning it gains.
  w.object.friction = c.get<double>("valve.friction", 0.05, non_negative());
  w.object.damping = c.get<double>("valve.damping", w.object.damping, non_negative());
  w.object.mass = c.get<double>("valve.mass", w.object.mass, positive());
  w.object.rim_radius = c.get<double>("valve.rim_radius", w.object.rim_radius, positive());
  w.object.spokes = c.get<int>("valve.spokes", w.object.spokes, between(3, 6));
  read_manipulator(c, w);
  read_physics(c, w.physics);
  c.validated("valve", [&] { w.validate(); });
  // Model mismatch: the plant's valve and AM where they differ from the planner's model.
  ValveWorldParams plant = w;
  plant.object.mass = c.get<double>("plant.valve.mass", w.object.mass, positive());
  plant.object.friction = c.get<double>("plant.valve.friction", w.object.friction, non_negative());
  plant.object.damping = c.get<double>("plant.valve.damping", w.object.damping, non_negative());
  read_plant_manipulator(c, plant);
  c.validated("plant", [&] { plant.validate(); });

  ValveTaskSettings t;
  t.start_distance = c.get<double>("task.start_height", t.start_distance, positive());
  t.retreat_distance = c.get<double>("task.retreat_height", t.retreat_distance, positive());
  t.approach_max_time = c.get<double>("task.approach_max_time", t.approach_max_time, positive());
  t.retreat_max_time = c.get<double>("task.retreat_max_time", t.retreat_max_time, positive());
  t.free_flight = read_free_flight_weights(c);

  // Table II's valve column, and where ValveTaskSettings departs from it (docs/tuning.md lists
  // the same, with the runs that measured each; every departure has its key, so the paper's
  // value is one --set away).
  t.q_pos = c.get<double>("weights.valve.Q_pos", t.q_pos, non_negative());
  // Q_att on roll and pitch only (TiltCost), the yaw free, as in the authors' valve code:
  // yawing swings the hook along the rim, which is how it finds the next spoke; with the yaw
  // held too, the AM failed to resume after the second disturbance (+0.33 rad in 5 s, seed 0).
  t.q_att = c.get<double>("weights.valve.Q_att", t.q_att, non_negative());
  t.yaw_free = c.get<bool>("weights.valve.yaw_free", t.yaw_free);
  // c_o = Q_o |o - o*| and Q_o = 30 (Table II: the square, 1): near o* the square's pull
  // fades while pushing a spoke still costs Q_f f^2, and at Q_o = 1 what a turn gains never
  // paid for that force (0 rad in 30 s).
  t.q_o = c.get<double>("weights.valve.Q_o", t.q_o, non_negative());
  t.object_shape = c.get_choice("weights.valve.object_shape", "absolute",
                                {"absolute", "quadratic"}) == "absolute"
                       ? ObjectCost::Shape::absolute
                       : ObjectCost::Shape::quadratic;
  // r_o of eq. (19) on the face of the spoke to push next, d_min = 1.5 cm; "hub": on the axis,
  // as the authors' code measures it, d_min = 0.08 m; "rim": the rim's centre line.
  const std::string distance_to =
      c.get_choice("weights.valve.distance_to", "spoke", {"spoke", "hub", "rim"});
  t.distance_to = distance_to == "hub"     ? ValveTaskSettings::DistanceTo::hub
                  : distance_to == "spoke" ? ValveTaskSettings::DistanceTo::spoke
                                           : ValveTaskSettings::DistanceTo::rim;
  t.q_d = c.get<double>("weights.valve.Q_d", t.q_d, non_negative());
  t.d_min = c.get<double>("weights.valve.d_min", distance_to == "spoke" ? 0.015 : 0.08,
                          non_negative());
  // Plus Q_v (z_EE - z_o)^2 (the authors' valve code), which draws the hook down to r_o's
  // height, hook_height below the valve plane.
  t.hook_height = c.get<double>("task.hook_height", t.hook_height, Range{-0.05, 0.05});
  if (distance_to == "spoke") {
    t.spoke_clearance = c.get<double>("task.spoke_clearance", t.spoke_clearance, Range{0.0, 0.05});
  }
  t.q_v = c.get<double>("weights.valve.Q_v", t.q_v, non_negative());
  t.q_f = c.get<double>("weights.valve.Q_f", t.q_f, non_negative());
  // 100 per step of unwanted contact (ValveCost's default: 10): at 10, the rod came down on
  // the wheel after a disturbance and turned it by friction until the AM slipped off.
  t.q_contact = c.get<double>("weights.valve.Q_contact", t.q_contact, non_negative());
  // Not in Table II: the pull term (PullCost; docs/tuning.md). Its largest charge, Q_pull
  // F_max = 100 per step, must not exceed Q_contact's.
  t.q_pull = c.get<double>("weights.valve.Q_pull", t.q_pull, non_negative());
  t.pull_max_force = c.get<double>("weights.valve.pull_max_force", t.pull_max_force, positive());
  t.pull_band = c.get<double>("weights.valve.pull_band", t.pull_band, positive());
  t.pull_rate_scale =
      c.get<double>("weights.valve.pull_rate_scale", t.pull_rate_scale, positive());
  t.resistance_margin =
      c.get<double>("task.resistance_margin", t.resistance_margin, non_negative());
  if (!c.get<bool>("task.learn_resistance", t.learn_resistance.has_value())) {
    t.learn_resistance.reset();
  }
  // Midway between the hub and the rim (the paper's wheel: 6.5 cm).
  t.insert_radius = c.get<double>(
      "task.insert_radius", 0.5 * (w.object.hub_radius + w.object.rim_radius), positive());
  t.insert_depth = c.get<double>("task.insert_depth", t.insert_depth, Range{-0.02, 0.05});
  t.approach_from = c.get_choice("task.approach_from", "side", {"side", "above"}) == "above"
                        ? ValveTaskSettings::ApproachFrom::above
                        : ValveTaskSettings::ApproachFrom::side;
  read_safety(c, w, w.impedance, t.safety);
  t.safety.q_envelope =
      c.get<double>("weights.valve.Q_envelope", t.safety.q_envelope, non_negative());

  ValveScenario s;
  s.contact = t.safety.contact;
  c.validated("task", [&] {
    s.task = make_valve_task(w, t, std::move(reference), std::move(interaction), plant);
  });
  s.task.name = name;
  const auto& v = w.object;
  s.meta = {{"object", "valve"},
            {"centre", {v.centre.x(), v.centre.y(), v.centre.z()}},
            {"heading", v.heading},
            {"radius", v.rim_radius},
            {"rim_section_radius", v.rim_section_radius},
            {"spokes", v.spokes},
            {"spoke_radius", v.spoke_radius},
            {"hub_radius", v.hub_radius},
            {"hub_height", v.hub_height},
            {"am", manipulator_meta(w.geometry)}};
  return s;
}

}  // namespace amppi::examples
