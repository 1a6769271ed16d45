// TermCost: a Cost made of named terms, each with a stage and a terminal weight, that reports every
// term's weighted value on its own (what the paper's Fig. 6 plots) as well as their sum.
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

namespace amppi {

/// What a term of a TermCost<State, ...> must provide.
///
/// Minimum API:
/// - `static constexpr std::string_view name = "...";`  its label in logs and plots;
/// - either `double operator()(const State& x) const`  (used at every stage and at the terminal),
/// - or `double operator()(const State& x, const Input& u, double t) const`  (a stage-only term,
///   e.g. an input penalty; it contributes 0 to the terminal cost).
/// A term holds its own parameters (references, Q matrices); it must be copyable, as the solver
/// copies the cost at every update.
template <class T>
concept NamedCostTerm = std::copy_constructible<T> && requires {
  { T::name } -> std::convertible_to<std::string_view>;
};

/// A cost J = sum_k w_k c_k(x) over named terms c_k, with separate stage and terminal weights
/// (Table II's per-mode weights are what the weights are for; a term's own Q stays inside it).
/// It satisfies amppi::CostFor<TermCost<State, Terms...>, M> for any model M with State = M::State.
/// Evaluation is a fold over a tuple: no allocation, no virtual calls.
///
///   using MyCost = TermCost<MyState, PoseCost, ObjectCost>;
///   MyCost cost;
///   cost.term<PoseCost>().goal_position = ...;
///   cost.set_weight("object", 0.0);            // a mode switch
///   auto parts = cost.stage_terms(x, u, t);    // std::array<double, 2>, in MyCost::names order
template <class State, NamedCostTerm... Terms>
class TermCost {
 public:
  static constexpr std::size_t size = sizeof...(Terms);  ///< Number of terms.
  using Values = std::array<double, size>;               ///< One value per term, in `names` order.
  /// The terms' names, in order.
  static constexpr std::array<std::string_view, size> names{std::string_view(Terms::name)...};

  TermCost() = default;
  /// Takes the terms with their parameters; weights keep their defaults.
  explicit TermCost(Terms... terms) : terms_(std::move(terms)...) {}

  /// Weights of the terms at the stages (default 1) and at the terminal state (default 0).
  Values stage_weights = filled(1.0);
  Values terminal_weights = filled(0.0);  ///< Terminal weights (default 0), as stage_weights.

  /// Index of the term called `name`; throws std::invalid_argument if there is none.
  static constexpr std::size_t index(std::string_view name) {
    for (std::size_t i = 0; i < size; ++i) {
      if (names[i] == name) return i;
    }
    throw std::invalid_argument("amppi::TermCost: no term named '" + std::string(name) + "'");
  }

  /// Sets the stage weight (and, if given, the terminal weight) of the term called `name`.
  void set_weight(std::string_view name, double stage, std::optional<double> terminal = {}) {
    const std::size_t i = index(name);
    stage_weights[i] = stage;
    if (terminal) terminal_weights[i] = *terminal;
  }

  /// The term of type T (the first, if several have that type), or the I-th term.
  template <class T>
  T& term() {
    return std::get<T>(terms_);
  }
  /// The term of type T, const.
  template <class T>
  const T& term() const {
    return std::get<T>(terms_);
  }
  /// The I-th term.
  template <std::size_t I>
  auto& term() {
    return std::get<I>(terms_);
  }
  /// The I-th term, const.
  template <std::size_t I>
  const auto& term() const {
    return std::get<I>(terms_);
  }

  /// Each term's weighted stage value w_k c_k(x, u, t), in `names` order.
  template <class Input>
  Values stage_terms(const State& x, const Input& u, double t) const {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return Values{stage_weights[I] * stage_value(std::get<I>(terms_), x, u, t)...};
    }
    (std::index_sequence_for<Terms...>{});
  }

  /// Each term's weighted terminal value, in `names` order (0 for stage-only terms).
  Values terminal_terms(const State& x) const {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return Values{terminal_weights[I] * terminal_value(std::get<I>(terms_), x)...};
    }
    (std::index_sequence_for<Terms...>{});
  }

  /// The stage cost c(x, u, t) = sum of stage_terms (the Cost concept's `stage`). A term whose
  /// weight is 0 is not evaluated.
  template <class Input>
  double stage(const State& x, const Input& u, double t) const {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return (0.0 + ... +
              (stage_weights[I] == 0.0
                   ? 0.0
                   : stage_weights[I] * stage_value(std::get<I>(terms_), x, u, t)));
    }
    (std::index_sequence_for<Terms...>{});
  }

  /// The terminal cost c_term(x) = sum of terminal_terms (the Cost concept's `terminal`).
  double terminal(const State& x) const {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
      return (0.0 + ... +
              (terminal_weights[I] == 0.0
                   ? 0.0
                   : terminal_weights[I] * terminal_value(std::get<I>(terms_), x)));
    }
    (std::index_sequence_for<Terms...>{});
  }

 private:
  static constexpr Values filled(double v) {
    Values a{};
    a.fill(v);
    return a;
  }

  template <class T, class Input>
  static double stage_value(const T& term, const State& x, const Input& u, double t) {
    if constexpr (requires {
                    { term(x, u, t) } -> std::convertible_to<double>;
                  }) {
      return term(x, u, t);
    } else {
      static_assert(
          requires {
            { term(x) } -> std::convertible_to<double>;
          },
          "amppi::TermCost: a term needs `double operator()(const State&) const` or "
          "`double operator()(const State&, const Input&, double t) const`");
      return term(x);
    }
  }

  template <class T>
  static double terminal_value(const T& term, const State& x) {
    if constexpr (requires {
                    { term(x) } -> std::convertible_to<double>;
                  }) {
      return term(x);
    } else {
      return 0.0;  // a stage-only term
    }
  }

  std::tuple<Terms...> terms_;
};

}  // namespace amppi
