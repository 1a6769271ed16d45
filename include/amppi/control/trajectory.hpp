// A time-stamped reference trajectory (pose, twist, acceleration) sampled at any time: how the
// impedance controller and the runtime read the planner's released references.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "amppi/control/detail/validation.hpp"
#include "amppi/control/reference.hpp"
#include "amppi/lie/so3.hpp"

namespace amppi {

/// Knots (t_i, x_r,i) with strictly increasing times. A knot's `acceleration` is the a_r held
/// over the segment that ends at it (as ReferenceIntegrator::step stores it), so a rollout of
/// the planner can be pushed knot by knot as it is.
///
/// Between knots i and i+1, at s = (t - t_i) / (t_{i+1} - t_i):
/// - position: cubic Hermite from the knots' positions and velocities (exact for a constant
///   acceleration, C^1 across knots when the knots are consistent);
/// - linear and angular velocity: linear interpolation (exact for a constant acceleration);
/// - attitude: geodesic interpolation (slerp) between the knots' attitudes;
/// - acceleration: that of knot i+1, the one held over the segment.
/// Every quantity but the acceleration is continuous in t. Before the first knot the first knot
/// is returned; after the last, its pose is held with zero twist and zero acceleration.
class ReferenceTrajectory {
 public:
  /// Removes every knot (keeps the capacity).
  void clear() {
    times_.clear();
    knots_.clear();
  }

  /// Appends a knot; throws std::invalid_argument unless `time` is finite and later than the
  /// last knot's.
  void push_back(double time, const ReferenceState& x_r) {
    if (!std::isfinite(time) || (!times_.empty() && !(time > times_.back()))) {
      detail::fail_parameter(
          "ReferenceTrajectory", "time", detail::to_text(time),
          times_.empty() ? std::string("finite")
                         : "finite and > the last knot's time " + detail::to_text(times_.back()));
    }
    times_.push_back(time);
    knots_.push_back(x_r);
  }

  /// Reserves room for n knots, so that refilling a trajectory of the same length never
  /// allocates.
  void reserve(std::size_t n) {
    times_.reserve(n);
    knots_.reserve(n);
  }

  /// The reference at time t (see the class comment); throws std::out_of_range if empty.
  ReferenceState sample(double t) const {
    if (knots_.empty()) {
      throw std::out_of_range("amppi::ReferenceTrajectory::sample: the trajectory is empty");
    }
    if (!(t > times_.front())) return knots_.front();  // also NaN: the first knot
    if (t >= times_.back()) {
      ReferenceState hold = knots_.back();
      if (t > times_.back()) {
        hold.linear_velocity.setZero();
        hold.angular_velocity.setZero();
        hold.acceleration.setZero();
      }
      return hold;
    }
    // First knot later than t: the segment is [i - 1, i].
    const auto i = static_cast<std::size_t>(std::upper_bound(times_.begin(), times_.end(), t) -
                                            times_.begin());
    const ReferenceState& a = knots_[i - 1];
    const ReferenceState& b = knots_[i];
    const double h = times_[i] - times_[i - 1];
    const double s = (t - times_[i - 1]) / h;

    ReferenceState out;
    const double s2 = s * s;
    const double s3 = s2 * s;
    out.position = (2.0 * s3 - 3.0 * s2 + 1.0) * a.position +
                   ((s3 - 2.0 * s2 + s) * h) * a.linear_velocity +
                   (-2.0 * s3 + 3.0 * s2) * b.position + ((s3 - s2) * h) * b.linear_velocity;
    out.linear_velocity = (1.0 - s) * a.linear_velocity + s * b.linear_velocity;
    out.angular_velocity = (1.0 - s) * a.angular_velocity + s * b.angular_velocity;
    out.attitude = so3::interpolate(a.attitude, b.attitude, s);
    out.acceleration = b.acceleration;
    return out;
  }

  /// Time of the first knot [s]; 0 when empty.
  double start_time() const { return times_.empty() ? 0.0 : times_.front(); }
  /// Time of the last knot [s]; 0 when empty.
  double end_time() const { return times_.empty() ? 0.0 : times_.back(); }
  /// Whether there are no knots.
  bool empty() const { return knots_.empty(); }
  /// Number of knots.
  std::size_t size() const { return knots_.size(); }

  /// Knot i and its time, for inspection and logging.
  double time(std::size_t i) const { return times_.at(i); }
  /// Knot i; throws std::out_of_range if i >= size().
  const ReferenceState& knot(std::size_t i) const { return knots_.at(i); }

 private:
  std::vector<double> times_;
  std::vector<ReferenceState> knots_;
};

}  // namespace amppi
