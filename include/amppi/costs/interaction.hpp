// The interaction costs of the paper's §III-C, eqs. (18)-(21), and the two the tasks need beyond
// them (floor clearance, unwanted contact), as TermCost terms on an InteractionState; and DoorCost
// and ValveCost, the paper's interaction-mode costs with Table II's weights as defaults.
//
// Each term holds its own Q and reference and evaluates one state; TermCost sums them and reports
// each on its own (stage_terms / terminal_terms), which is what Fig. 6 plots. The terms only read
// InteractionState's fields (amppi/bullet/interaction_state.hpp, which needs no Bullet).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <string_view>

#include <Eigen/Core>

#include "amppi/bullet/interaction_state.hpp"
#include "amppi/control/detail/validation.hpp"
#include "amppi/costs/pose.hpp"
#include "amppi/costs/term_cost.hpp"

namespace amppi {

/// c_o = Q_o (o - o*)^2, eq. (18) with n_o = 1; or Q_o |o - o*| with `shape` = absolute.
///
/// The valve and door tasks use the absolute error, as the paper's authors' valve code does:
/// the quadratic's pull vanishes near o*, and a few tenths of a radian short of it what moving
/// the object on gains no longer pays for the contact force (eq. 20) it takes, so the planner
/// lets the hook rest and the object stops short; |o - o*| pulls as hard at 0.2 rad as at 6.
struct ObjectCost {
  /// How the error is weighted.
  enum class Shape {
    quadratic,  ///< Q_o (o - o*)^2, eq. (18)
    absolute,   ///< Q_o |o - o*|
  };
  /// Its name in a TermCost.
  static constexpr std::string_view name = "object";
  double reference = 0.0;  ///< o* [rad]
  double weight = 150.0;   ///< Q_o (Table II, door) [1/rad^2; 1/rad when absolute]
  Shape shape = Shape::quadratic;  ///< eq. (18) unless set

  /// Eq. (18) (or its absolute form) at x, from x.object_angle.
  template <class State>
  double operator()(const State& x) const {
    const double e = x.object_angle - reference;
    return shape == Shape::absolute ? weight * std::abs(e) : weight * e * e;
  }
};

/// c_d = 0 if d < d_min, else Q_d (d - d_min), eq. (19), with d = |r_EE - r_o| and r_o the
/// world's object point (x.object_point: the closest point of the handle's bar axis or of the
/// gap behind it, door, see DoorParams::DistanceReference; of the rim's centre line, valve), or
/// a fixed point when `point` is set.
///
/// For the valve, r_o can also be the spoke the hook should push next (`spokes`, the valve
/// example's default) or a fixed point on the axis just below the hub (`point`; the paper's
/// authors measure the hook's distance to the valve's link frame, on the axis: Table II's
/// d_min = 0.08 m is then a ball inside the 0.11 m rim). Measured from the rim's centre line,
/// d < 0.08 m holds anywhere in a torus around the rim, above or outside the wheel, and nothing
/// draws a hook that slipped off back between the spokes. `vertical_weight` draws the hook down
/// to r_o's height where eq. (19) alone would leave it hovering over the wheel.
struct DistanceCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "distance";
  double weight = 100.0;         ///< Q_d [1/m]
  double threshold = 0.03;       ///< d_min [m] (Table II, door)
  /// r_o on a wheel's spokes: the face of the spoke that the hook would push to turn the wheel
  /// in `direction`, i.e. the nearest spoke ahead of the hook in that direction, at the hook's
  /// distance from the axis (clamped to the spoke), `offset` behind the spoke's axis. Pulling
  /// the hook to it puts the hook where pushing turns the wheel the way the object term wants,
  /// from anywhere over the wheel; a hook that slips over a spoke is drawn to the next one.
  // GCC's -Wmaybe-uninitialized misfires on copies of a disengaged std::optional of an
  // aggregate (GCC bug 80635); it is reported at this struct, so it is silenced here alone.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
  struct Spokes {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< the hub's centre in F_W; axis z_W
    double heading = 0.0;        ///< x_V from x_W [rad]; spoke 0 at x.object_angle from x_V
    int count = 3;               ///< spokes, evenly spaced
    double inner_radius = 0.03;  ///< r_o's nearest distance from the axis [m]
    double outer_radius = 0.09;  ///< r_o's farthest distance from the axis [m]
    double offset = 0.02;        ///< r_o behind the spoke's axis, across the spoke [m]
    double height = 0.0;         ///< r_o's height over the hub's centre [m]
    /// r_o's height while the hook is farther from the axis than outer_radius (over or outside
    /// the rim), so that a hook beside the wheel is drawn over the rim, not into it [m].
    double clear_height = 0.03;
    int direction = 1;           ///< +1: push the spokes towards increasing o; -1: decreasing

    /// Throws std::invalid_argument naming the first bad field: count >= 1, 0 <= inner_radius
    /// <= outer_radius, offset >= 0, direction +1 or -1, everything finite.
    void validate() const {
      const std::string owner = "DistanceCost::Spokes";
      detail::require_finite(owner, "centre", centre);
      for (const auto& [field, value] :
           {std::pair{"heading", heading}, std::pair{"height", height},
            std::pair{"clear_height", clear_height}}) {
        if (!std::isfinite(value)) {
          detail::fail_parameter(owner, field, detail::to_text(value), "finite");
        }
      }
      if (count < 1) detail::fail_parameter(owner, "count", detail::to_text(count), ">= 1");
      if (!(std::isfinite(inner_radius) && inner_radius >= 0.0)) {
        detail::fail_parameter(owner, "inner_radius", detail::to_text(inner_radius),
                               "finite and >= 0");
      }
      if (!(std::isfinite(outer_radius) && outer_radius >= inner_radius)) {
        detail::fail_parameter(owner, "outer_radius", detail::to_text(outer_radius),
                               "finite and >= inner_radius = " + detail::to_text(inner_radius));
      }
      if (!(std::isfinite(offset) && offset >= 0.0)) {
        detail::fail_parameter(owner, "offset", detail::to_text(offset), "finite and >= 0");
      }
      if (direction != 1 && direction != -1) {
        detail::fail_parameter(owner, "direction", detail::to_text(direction), "+1 or -1");
      }
    }

    /// r_o for a hook at `hook` (F_W) with the wheel at `object_angle`.
    Eigen::Vector3d target(const Eigen::Vector3d& hook, double object_angle) const {
      const Eigen::Vector3d p = hook - centre;
      const double sector = 2.0 * std::numbers::pi / count;
      const double hook_angle = std::atan2(p.y(), p.x()) - heading;  // in V
      // From the hook to the next spoke in `direction`, in [0, sector).
      double ahead = direction > 0 ? object_angle - hook_angle : hook_angle - object_angle;
      ahead -= sector * std::floor(ahead / sector);
      const double spoke = heading + hook_angle + direction * ahead;  // in F_W
      const double hook_radius = std::hypot(p.x(), p.y());
      const double radius = std::clamp(hook_radius, inner_radius, outer_radius);
      const Eigen::Vector3d along(std::cos(spoke), std::sin(spoke), 0.0);
      const Eigen::Vector3d across(-along.y(), along.x(), 0.0);  // towards increasing o
      const double z = hook_radius > outer_radius ? clear_height : height;
      return centre + radius * along - (direction * offset) * across +
             Eigen::Vector3d(0.0, 0.0, z);
    }
  };
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

  /// r_o fixed in F_W instead of x.object_point (the valve's hub); empty: x.object_point.
  std::optional<Eigen::Vector3d> point{};
  /// r_o on a wheel's spokes (see Spokes); takes precedence over `point`.
  std::optional<Spokes> spokes{};
  /// Q_v: adds Q_v (z_EE - z_o)^2, the height of the hook tip over r_o (the authors' valve
  /// code has this term). 0: eq. (19) alone.
  double vertical_weight = 0.0;

  /// Eq. (19) at x, from x.end_effector and r_o: `spokes`, `point` or x.object_point (F_W).
  template <class State>
  double operator()(const State& x) const {
    const Eigen::Vector3d r_o = spokes  ? spokes->target(x.end_effector, x.object_angle)
                                : point ? *point
                                        : x.object_point;
    const Eigen::Vector3d r = x.end_effector - r_o;
    const double d = r.norm();
    const double c = d < threshold ? 0.0 : weight * (d - threshold);
    return vertical_weight == 0.0 ? c : c + vertical_weight * r.z() * r.z();
  }
};

/// c_f = Q_f f_i^T f_i, eq. (20), f_i the hook's contact force averaged over the last step.
struct ForceCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "force";
  double weight = 1.0;  ///< Q_f [1/N^2]

  /// Eq. (20) at x, from x.hook_force (F_W).
  template <class State>
  double operator()(const State& x) const {
    return weight * x.hook_force.squaredNorm();
  }
};

/// c_or = Q_or (1 - cos gamma), eq. (21). gamma in [0, pi/2] is the angle between the door's
/// surface normal (of its handle side) and the rod seen from the hook (hook -> body): 0 when the
/// AM faces the door squarely; a rod pointing away from the door counts as gamma = pi/2.
struct OrthogonalityCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "orthogonality";
  double weight = 100.0;  ///< Q_or

  /// Eq. (21) at x, from x.object_normal and x.rod_direction (F_W).
  template <class State>
  double operator()(const State& x) const {
    const double cos_gamma = std::clamp(-x.object_normal.dot(x.rod_direction), 0.0, 1.0);
    return weight * (1.0 - cos_gamma);
  }
};

/// Floor clearance (not in the paper; its authors' code has it): 0 above `threshold`, rising
/// linearly to `weight` at zero clearance and beyond it below the floor:
/// weight (1 - clearance / threshold).
struct FloorCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "floor";
  double weight = 100.0;   ///< cost at zero clearance
  double threshold = 0.1;  ///< clearance below which it acts [m]

  /// The floor cost at x, from x.floor_clearance.
  template <class State>
  double operator()(const State& x) const {
    return x.floor_clearance < threshold ? weight * (1.0 - x.floor_clearance / threshold) : 0.0;
  }
};

/// Unwanted contact (not in the paper; its authors' code charges 100 per step in free flight):
/// `weight` for every step in which the platform or the rod touched the object, or the AM
/// touched the floor; with a `margin`, also weight (1 - g / margin) for a step in which the
/// platform or the rod came within g < margin of the object without touching it.
///
/// Why a margin: the plant never runs exactly the rollout that chose the plan (latency, the
/// hold window, sensing noise, a model that is not exact), and a plan whose rod passes 1 mm
/// over the door's bar touches it in the plant a few times in a hundred: the charge of a
/// touch alone cannot tell a rollout that kept 1 mm from one that kept 1 cm (docs/tuning.md).
/// The margin is capped at InteractionState::kClearanceHorizon, as far as the physics engine
/// reports gaps. Default 0: a touch alone counts.
struct UnwantedContactCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "contact";
  double weight = 10.0;  ///< cost of a step with unwanted contact
  double margin = 0.0;   ///< gap to the object below which a near miss is charged [m]

  /// `weight` if x.unwanted_contact; else the near-miss charge from x.unwanted_clearance.
  template <class State>
  double operator()(const State& x) const {
    if (x.unwanted_contact) return weight;
    if (margin > 0.0 && x.unwanted_clearance < margin) {
      return weight * (1.0 - x.unwanted_clearance / margin);
    }
    return 0.0;
  }
};

/// Tilt (not in the paper): Q_tilt theta^2, theta the angle between z_B and z_W. Table II
/// leaves the attitude free while interacting with the door (Q_att = 0); with the paper's
/// angular noise a rollout can then roll the platform over, which nothing else penalises. A
/// small weight keeps it upright and leaves the yaw (which eq. (21) steers) and the slight roll
/// the hook needs free. Default 0: the paper's cost.
struct TiltCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "tilt";
  double weight = 0.0;  ///< Q_tilt [1/rad^2]

  /// Q_tilt theta^2 at x, from x.body.attitude.
  template <class State>
  double operator()(const State& x) const {
    if (weight == 0.0) return 0.0;
    const double c = std::clamp(x.body.attitude(2, 2), -1.0, 1.0);  // z_B . z_W
    const double theta = std::acos(c);
    return weight * theta * theta;
  }
};

/// Pulling towards o* (not in the paper): Q_p |s| g (F_max - min(f_t, F_max)), with
/// s = clamp((o* - o) / band, -1, 1), f_t = sign(s) f_i . t >= 0 the part of the hook's force
/// f_i (eq. 20) along t, the unit direction in which the object's point r_o moves as o grows
/// (x.object_motion): the force that turns the object towards o*; and
/// g = clamp(1 - sign(s) do/dt / rate_scale, 0, 1) while the hook touches the object (else 1),
/// which lets go once the hook turns it towards o* at rate_scale: from then on eq. (18) sees the
/// progress. Only the hook's turning counts: a rod that rests on the valve's rim and turns it
/// by friction earns nothing here (with any turning counted, the paper's disturbance run came
/// down on the rim after a lift, pressed on, and crashed). Default 0: the paper's cost.
///
/// Why: eq. (18) changes only once the object moves, and a hinge or valve with friction moves
/// only once the hook pushes past its breakaway force (a 1 N m door hinge: 3 N at the handle).
/// Below that every rollout leaves o where it was, so the rollouts that push cost only more
/// (eq. 20) and the optimizer settles on not pushing: the hook rested behind the bar touching
/// nothing for 20 s (docs/tuning.md). This term charges for the force not applied, so the
/// rollouts that push harder are cheaper before anything moves; with eq. (20) the cheapest push
/// is f_t = Q_p |s| / (2 Q_f), capped at F_max, and it fades within `band` of o*, so the hook
/// never leans on an object held at o* (a door at its stop).
struct PullCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "pull";
  double weight = 0.0;      ///< Q_p [1/N]
  double reference = 0.0;   ///< o* [rad] (the task keeps it equal to ObjectCost's)
  double band = 0.1;        ///< |o* - o| below which the pull fades linearly to 0 [rad]
  double max_force = 10.0;  ///< F_max: a push beyond it earns nothing more [N]
  /// The rate towards o* at which the term has let go entirely [rad/s]; infinity: never.
  double rate_scale = 0.3;

  /// The pull cost at x, from x.object_angle, x.object_rate, x.hook_force and x.object_motion.
  template <class State>
  double operator()(const State& x) const {
    if (weight == 0.0) return 0.0;
    const double s = std::clamp((reference - x.object_angle) / band, -1.0, 1.0);
    const double towards = s >= 0.0 ? 1.0 : -1.0;
    const double lever = x.object_motion.norm();
    const double along = lever > 1e-9 ? x.hook_force.dot(x.object_motion) / lever : 0.0;
    const double pushed = std::clamp(towards * along, 0.0, max_force);
    const double still =
        x.hook_contact ? std::clamp(1.0 - towards * x.object_rate / rate_scale, 0.0, 1.0) : 1.0;
    return weight * std::abs(s) * still * (max_force - pushed);
  }
};

/// The reference's envelope (not in the paper): 0 while the reference position r_r lies within
/// `max_distance` of the AM's position r_B and at least `min_height` above F_W's origin plane,
/// else `weight` times the distance outside, |r_r - r_B| - max_distance plus min_height - r_r,z.
///
/// Why: nothing else keeps the planned reference near the AM. Pressed against an object or the
/// floor, the AM no longer follows its reference, and a rollout that drives r_r on costs nothing
/// more until the spring's force K_v |r_r - r_B| exceeds what the platform can produce: a valve
/// run's reference dived metres below the floor while the AM sat on the wheel. With
/// max_distance = F_max / K_v (the tasks' default, reference_envelope) the spring never asks for
/// more than the platform's bound, and the rollouts, which simulate exactly what is released,
/// keep the reference where the controller can follow it. Linear outside the envelope, so that
/// it pulls a stray reference back as hard from 1 cm out as from 1 m.
struct ReferenceEnvelopeCost {
  /// Its name in a TermCost.
  static constexpr std::string_view name = "envelope";
  double weight = 1000.0;  ///< per metre outside, per step [1/m]
  double max_distance = std::numeric_limits<double>::infinity();  ///< |r_r - r_B| [m]
  double min_height = -std::numeric_limits<double>::infinity();   ///< r_r,z [m]

  /// The envelope cost at x, from x.reference.position and x.body.position.
  template <class State>
  double operator()(const State& x) const {
    const double beyond = (x.reference.position - x.body.position).norm() - max_distance;
    const double below = min_height - x.reference.position.z();
    return weight * (std::max(0.0, beyond) + std::max(0.0, below));
  }
};

/// The door task's cost in interaction mode, Table II: Q_d 100, d_min 0.03 m, Q_f 1, Q_o 150
/// with o* = 90 deg, Q_or 100, Q_pos 0, Q_att 0; plus floor clearance and unwanted contact.
/// Terms, in order: pose (17), object (18), distance (19), force (20), orthogonality (21),
/// floor, contact, tilt (off), pull (off), envelope (unbounded). Weights live in each term; the
/// TermCost stage weights (all 1) switch terms on and off (e.g. for the approach and retreat
/// modes).
template <class State>
class DoorCostFor
    : public TermCost<State, PoseCost, ObjectCost, DistanceCost, ForceCost, OrthogonalityCost,
                      FloorCost, UnwantedContactCost, TiltCost, PullCost, ReferenceEnvelopeCost> {
  using Base = TermCost<State, PoseCost, ObjectCost, DistanceCost, ForceCost, OrthogonalityCost,
                        FloorCost, UnwantedContactCost, TiltCost, PullCost, ReferenceEnvelopeCost>;

 public:
  DoorCostFor()
      : Base(PoseCost{.position_weight = 0.0, .attitude_weight = 0.0},
             ObjectCost{.reference = std::numbers::pi / 2, .weight = 150.0},
             DistanceCost{.weight = 100.0, .threshold = 0.03}, ForceCost{.weight = 1.0},
             OrthogonalityCost{.weight = 100.0}, FloorCost{}, UnwantedContactCost{}, TiltCost{},
             PullCost{}, ReferenceEnvelopeCost{}) {}
};

/// The valve task's cost in interaction mode, Table II: Q_d 100, d_min 0.08 m, Q_f 1, Q_o 1
/// (o* = 0, set it), Q_pos 0, Q_att 10; plus floor clearance and unwanted contact. Terms, in
/// order: pose (17), object (18), distance (19), force (20), floor, contact, tilt (off), pull
/// (off), envelope (unbounded).
template <class State>
class ValveCostFor
    : public TermCost<State, PoseCost, ObjectCost, DistanceCost, ForceCost, FloorCost,
                      UnwantedContactCost, TiltCost, PullCost, ReferenceEnvelopeCost> {
  using Base = TermCost<State, PoseCost, ObjectCost, DistanceCost, ForceCost, FloorCost,
                        UnwantedContactCost, TiltCost, PullCost, ReferenceEnvelopeCost>;

 public:
  ValveCostFor()
      : Base(PoseCost{.position_weight = 0.0, .attitude_weight = 10.0},
             ObjectCost{.reference = 0.0, .weight = 1.0},
             DistanceCost{.weight = 100.0, .threshold = 0.08}, ForceCost{.weight = 1.0},
             FloorCost{}, UnwantedContactCost{}, TiltCost{}, PullCost{}, ReferenceEnvelopeCost{}) {}
};

/// The costs on the Bullet worlds' state.
using DoorCost = DoorCostFor<InteractionState>;
using ValveCost = ValveCostFor<InteractionState>;  ///< ValveCostFor on InteractionState.

}  // namespace amppi
