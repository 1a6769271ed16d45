// The mode machine of section IV-E: approach -> interaction -> retreat -> done, switched by time
// (as the paper does) or by task criteria with a timeout, recording every transition.
#pragma once

#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace amppi::runtime {

/// Task phase of section IV-E, in order: approach the object, interact with it, retreat from
/// it, done (final; no further transitions).
enum class Mode { approach, interaction, retreat, done };

/// The mode's name: "approach", "interaction", "retreat" or "done".
[[nodiscard]] constexpr std::string_view to_string(Mode m) {
  switch (m) {
    case Mode::approach: return "approach";
    case Mode::interaction: return "interaction";
    case Mode::retreat: return "retreat";
    case Mode::done: return "done";
  }
  return "?";
}

/// When a mode ends. With no criterion, after `max_time` (the paper's timed switching). With a
/// criterion, as soon as it has held for `hold_time` once `min_time` has passed, or at
/// `max_time` at the latest (a timeout).
template <class State>
struct ModeRule {
  double min_time = 0.0;  ///< Time in the mode before the criterion counts [s].
  double max_time = std::numeric_limits<double>::infinity();  ///< Mode's duration or timeout [s].
  double hold_time = 0.0;  ///< How long the criterion must hold without a break [s].
  std::function<bool(const State&, double t)> criterion;  ///< empty: by time only
};

/// A recorded mode change.
struct Transition {
  /// When it happened [s].
  double time = 0.0;
  /// The mode left.
  Mode from = Mode::approach;
  /// The mode entered.
  Mode to = Mode::approach;
  std::string reason;  ///< "time", "criterion" or "timeout"
};

/// approach -> interaction -> retreat -> done, each ended by its ModeRule.
template <class State>
class ModeMachine {
 public:
  ModeMachine() = default;
  /// Rules that end approach, interaction and retreat. Starts in Mode::approach at t = 0.
  ModeMachine(ModeRule<State> approach, ModeRule<State> interaction, ModeRule<State> retreat)
      : rules_{std::move(approach), std::move(interaction), std::move(retreat)} {}

  /// The current mode.
  [[nodiscard]] Mode mode() const noexcept { return mode_; }
  /// Time the current mode was entered [s].
  [[nodiscard]] double entered_at() const noexcept { return entered_; }
  /// Every mode change so far, in order.
  [[nodiscard]] const std::vector<Transition>& transitions() const noexcept { return log_; }
  /// Time the machine entered `m` (NaN if it never did).
  [[nodiscard]] double entered(Mode m) const {
    if (m == Mode::approach) return 0.0;
    for (const auto& tr : log_) {
      if (tr.to == m) return tr.time;
    }
    return std::numeric_limits<double>::quiet_NaN();
  }

  /// Evaluates the current mode's rule at (x, t); returns true when the mode changed.
  bool update(const State& x, double t) {
    if (mode_ == Mode::done) return false;
    const ModeRule<State>& rule = rules_[static_cast<int>(mode_)];
    const double in_mode = t - entered_;
    std::string reason;
    if (rule.criterion) {
      const bool met = in_mode >= rule.min_time && rule.criterion(x, t);
      if (!met) {
        met_since_ = std::numeric_limits<double>::quiet_NaN();
      } else if (std::isnan(met_since_)) {
        met_since_ = t;
      }
      if (met && t - met_since_ >= rule.hold_time) reason = "criterion";
      else if (in_mode >= rule.max_time) reason = "timeout";
    } else if (in_mode >= rule.max_time) {
      reason = "time";
    }
    if (reason.empty()) return false;
    const Mode next = static_cast<Mode>(static_cast<int>(mode_) + 1);
    log_.push_back({t, mode_, next, reason});
    mode_ = next;
    entered_ = t;
    met_since_ = std::numeric_limits<double>::quiet_NaN();
    return true;
  }

 private:
  ModeRule<State> rules_[3];
  Mode mode_ = Mode::approach;
  double entered_ = 0.0;
  double met_since_ = std::numeric_limits<double>::quiet_NaN();
  std::vector<Transition> log_;
};

}  // namespace amppi::runtime
