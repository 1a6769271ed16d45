// The runtime's rates (release r_r, controller r_c, plant) and their tick arithmetic: the
// simulated clock counts plant ticks, so every period is a whole number of them.
#pragma once

#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>

namespace amppi::runtime {

/// Rates of the cascade of Fig. 2 [Hz]. Defaults: the paper's r_r = 10 Hz and r_c = 250 Hz, and
/// a plant (the "real" system's physics) at 1 kHz.
struct Rates {
  double release = 10.0;      ///< r_r: trajectory releases to the controller
  double controller = 250.0;  ///< r_c: impedance law evaluations
  double plant = 1000.0;      ///< physics steps of the plant

  /// Throws std::invalid_argument unless all rates are finite and positive, the plant is at
  /// least as fast as the controller and the controller as the release, and the controller and
  /// release periods are whole numbers of plant ticks.
  void validate() const {
    positive("release", release);
    positive("controller", controller);
    positive("plant", plant);
    whole("controller", plant / controller);
    whole("release", plant / release);
    if (controller < release) {
      fail("controller", controller, "at least the release rate " + text(release));
    }
  }

  /// Plant ticks per controller period.
  [[nodiscard]] std::int64_t controller_ticks() const { return ticks(plant / controller); }
  /// Plant ticks per release period.
  [[nodiscard]] std::int64_t release_ticks() const { return ticks(plant / release); }
  /// The plant period [s].
  [[nodiscard]] double tick() const { return 1.0 / plant; }

  /// Plant ticks in `seconds`, which must be a whole number of them (to 1e-9); else throws
  /// naming `what`.
  [[nodiscard]] std::int64_t ticks_in(double seconds, const std::string& what) const {
    const double n = seconds * plant;
    if (!(std::abs(n - std::round(n)) < 1e-6) || n < 1.0) {
      throw std::invalid_argument("amppi::runtime: " + what + " = " + text(seconds) +
                                  " s is not a whole number of plant ticks of " + text(tick()) +
                                  " s");
    }
    return static_cast<std::int64_t>(std::llround(n));
  }

 private:
  static std::string text(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  [[noreturn]] static void fail(const std::string& field, double value,
                                const std::string& expected) {
    throw std::invalid_argument("amppi::runtime::Rates: " + field + " = " + text(value) +
                                " (it should be " + expected + ")");
  }
  static void positive(const std::string& field, double v) {
    if (!(std::isfinite(v) && v > 0.0)) fail(field, v, "finite and > 0");
  }
  void whole(const std::string& field, double ratio) const {
    if (!(std::abs(ratio - std::round(ratio)) < 1e-9) || ratio < 1.0) {
      fail(field, field == "controller" ? controller : release,
           "a whole divisor of the plant rate " + text(plant));
    }
  }
  static std::int64_t ticks(double ratio) { return static_cast<std::int64_t>(std::llround(ratio)); }
};

}  // namespace amppi::runtime
