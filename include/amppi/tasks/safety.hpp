// What keeps a task's run safe, shared by every task (TaskSafetySettings): the platform's wrench
// bounds, the reference's envelope derived from them (ReferenceEnvelopeCost's settings) and the
// criterion that judges unwanted contact (the platform on the object, anything on the floor, the
// rod beyond a graze).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/impedance.hpp"
#include "amppi/costs/interaction.hpp"
#include "amppi/control/rigid_body.hpp"
#include "amppi/tasks/interaction_task.hpp"

namespace amppi {

/// The largest distance between the reference and the AM at which the impedance spring's force
/// is still one the platform can produce: min over the linear axes of (F_max,i - the weight's
/// share) / K_v,ii, with the weight m g on z (the spring's force adds to the hover's). Infinite
/// without a wrench limit; never below 5 cm, so that a tight bound still leaves the reference
/// room to lead the AM [m].
inline double reference_envelope_distance(const ImpedanceParams& impedance,
                                          const RigidBodyParams& body) {
  if (!impedance.wrench_limit) return std::numeric_limits<double>::infinity();
  const Vector6d& limit = *impedance.wrench_limit;
  double distance = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    const double margin = limit[i] - (i == 2 ? body.mass * body.gravity : 0.0);
    distance = std::min(distance, margin / impedance.stiffness(i, i));
  }
  return std::max(0.05, distance);
}

/// The lowest the reference may go: the floor plus the platform's height, so that the
/// platform tracking it keeps half its height clear of the floor [m].
inline double reference_envelope_min_height(double floor_height, double platform_height) {
  return floor_height + platform_height;
}

/// How a task's criteria judge contact other than the hook's (contact_criterion).
struct ContactCriterionSettings {
  /// The longest stretch in which the rod may touch the object: a graze as the hook slides
  /// onto a handle or a spoke, not a rod that rests on it [s]. The platform on the object, or
  /// any part on the floor, fails at once.
  double rod_graze_time = 0.5;

  /// Throws std::invalid_argument unless rod_graze_time is finite and >= 0.
  void validate() const {
    detail::require_non_negative("ContactCriterionSettings", "rod_graze_time", rod_graze_time);
  }
};

/// What every task's settings hold for its safety: the platform's wrench bounds, the reference's
/// envelope (ReferenceEnvelopeCost, in every mode) and the contact criterion.
struct TaskSafetySettings {
  /// The platform's bounds on the command wrench, set on the planner's model and the plant (the
  /// runtime's controller is the model's); empty: the world's own. Why: a rollout must not plan
  /// with forces the AM cannot produce, nor the plant be driven by them.
  std::optional<Vector6d> wrench_limit = fully_actuated_wrench_limit();
  /// ReferenceEnvelopeCost's weight [1/m]: per metre the reference strays outside its envelope.
  double q_envelope = 1000.0;
  /// The reference at most this far from the AM [m]; empty: reference_envelope_distance of the
  /// task's impedance and wrench bound (F_max / K_v).
  std::optional<double> envelope_distance;
  /// The reference at least this high [m]; empty: the floor plus the platform's height.
  std::optional<double> envelope_min_height;
  /// How the criteria judge contact other than the hook's.
  ContactCriterionSettings contact;

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const {
    const char* owner = "TaskSafetySettings";
    detail::require_non_negative(owner, "q_envelope", q_envelope);
    if (envelope_distance) detail::require_positive(owner, "envelope_distance", *envelope_distance);
    if (envelope_min_height && !std::isfinite(*envelope_min_height)) {
      detail::fail_parameter(owner, "envelope_min_height", detail::to_text(*envelope_min_height),
                             "finite");
    }
    contact.validate();
    if (wrench_limit) {
      for (int i = 0; i < 6; ++i) {
        detail::require_positive(owner, "wrench_limit[" + std::to_string(i) + "]",
                                 (*wrench_limit)[i]);
      }
    }
  }

  /// The envelope term for `world` (InteractionWorldParams, its impedance and wrench bound as
  /// the task set them), the defaults filled in.
  template <class WorldParams>
  [[nodiscard]] ReferenceEnvelopeCost envelope(const WorldParams& world) const {
    return {.weight = q_envelope,
            .max_distance = envelope_distance.value_or(
                reference_envelope_distance(world.impedance, world.body)),
            .min_height = envelope_min_height.value_or(reference_envelope_min_height(
                world.physics.floor_height, world.geometry.body_height))};
  }
};

/// "only the hook touched the `object`": fails when the platform touched the object or any part
/// of the AM the floor in any recorded period, or when the rod touched the object for longer
/// than settings.rod_graze_time at a stretch; the detail says which, when and how long.
inline TaskCriterion contact_criterion(const TaskRun& run, const std::string& object,
                                       const ContactCriterionSettings& settings = {}) {
  double platform_at = std::nan(""), floor_at = std::nan("");
  int platform_periods = 0, floor_periods = 0, rod_periods = 0;
  double longest_rod = 0.0, longest_rod_at = std::nan("");
  double stretch_start = std::nan("");
  double previous_time = std::nan("");
  for (const TaskSample& s : run.samples) {
    const InteractionState& x = s.state;
    if (x.platform_contact) {
      if (platform_periods++ == 0) platform_at = s.time;
    }
    if (x.floor_contact) {
      if (floor_periods++ == 0) floor_at = s.time;
    }
    if (x.rod_contact) {
      ++rod_periods;
      if (std::isnan(stretch_start)) stretch_start = std::isnan(previous_time) ? s.time : previous_time;
      if (s.time - stretch_start > longest_rod) {
        longest_rod = s.time - stretch_start;
        longest_rod_at = stretch_start;
      }
    } else {
      stretch_start = std::nan("");
    }
    previous_time = s.time;
  }
  const bool rod_ok = !(longest_rod > settings.rod_graze_time);
  const bool passed = platform_periods == 0 && floor_periods == 0 && rod_ok;
  char text[240];
  if (platform_periods > 0) {
    std::snprintf(text, sizeof text, "the platform touched the %s (first at t = %.2f s, %d periods)",
                  object.c_str(), platform_at, platform_periods);
  } else if (floor_periods > 0) {
    std::snprintf(text, sizeof text, "the AM touched the floor (first at t = %.2f s, %d periods)",
                  floor_at, floor_periods);
  } else if (!rod_ok) {
    std::snprintf(text, sizeof text,
                  "the rod rested on the %s for %.2f s from t = %.2f s (a graze is at most %.2f s)",
                  object.c_str(), longest_rod, longest_rod_at, settings.rod_graze_time);
  } else if (rod_periods > 0) {
    std::snprintf(text, sizeof text, "no unwanted contact beyond grazes of the rod (%d periods, "
                  "longest %.2f s)", rod_periods, longest_rod);
  } else {
    std::snprintf(text, sizeof text, "no unwanted contact");
  }
  return {"only the hook touched the " + object, passed, text};
}

}  // namespace amppi
