// Parameter checks shared by the control layer: throw std::invalid_argument naming the field and
// its value, in the form "amppi::Type: field = value (it should be ...)".
#pragma once

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace amppi::detail {

template <class T>
std::string to_text(const T& value) {
  std::ostringstream s;
  if constexpr (std::is_base_of_v<Eigen::DenseBase<T>, T>) {
    const Eigen::IOFormat one_line(Eigen::StreamPrecision, Eigen::DontAlignCols, ", ", "; ", "", "",
                                   "[", "]");
    s << value.format(one_line);
  } else {
    s << value;
  }
  return s.str();
}

[[noreturn]] inline void fail_parameter(const std::string& owner, const std::string& field,
                                        const std::string& value, const std::string& expected) {
  throw std::invalid_argument("amppi::" + owner + ": " + field + " = " + value + " (it should be " +
                              expected + ")");
}

inline void require_positive(const std::string& owner, const std::string& field, double v) {
  if (!(std::isfinite(v) && v > 0.0)) fail_parameter(owner, field, to_text(v), "finite and > 0");
}

inline void require_non_negative(const std::string& owner, const std::string& field, double v) {
  if (!(std::isfinite(v) && v >= 0.0)) fail_parameter(owner, field, to_text(v), "finite and >= 0");
}

/// Largest size of a body's part [m] (a door's width, a rim's radius, the AM's rod): the
/// worlds' contact margins and tolerances are millimetres to centimetres, meant for bodies of
/// centimetres to metres; far beyond that a size is a typo, and 1e300 gives infinities.
inline constexpr double kMaxBodySize = 100.0;
/// Largest mass of a body [kg], for the same reason.
inline constexpr double kMaxBodyMass = 1e4;
/// Farthest placement of a body from the world's origin [m]: within it a double keeps the
/// contact tolerances to well under a micrometre.
inline constexpr double kMaxPlacement = 1e4;

/// A size of a body's part: finite, > 0 and at most kMaxBodySize.
inline void require_size(const std::string& owner, const std::string& field, double v) {
  if (!(std::isfinite(v) && v > 0.0 && v <= kMaxBodySize)) {
    fail_parameter(owner, field, to_text(v), "> 0 and at most " + to_text(kMaxBodySize) + " m");
  }
}

/// A body's mass: finite, > 0 and at most kMaxBodyMass.
inline void require_mass(const std::string& owner, const std::string& field, double v) {
  if (!(std::isfinite(v) && v > 0.0 && v <= kMaxBodyMass)) {
    fail_parameter(owner, field, to_text(v), "> 0 and at most " + to_text(kMaxBodyMass) + " kg");
  }
}

template <class Derived>
void require_finite(const std::string& owner, const std::string& field,
                    const Eigen::MatrixBase<Derived>& m) {
  if (!m.allFinite()) fail_parameter(owner, field, to_text(m.eval()), "finite");
}

/// A body's placement: finite and at most kMaxPlacement from the origin.
template <class Derived>
void require_placement(const std::string& owner, const std::string& field,
                       const Eigen::MatrixBase<Derived>& p) {
  if (!(p.allFinite() && p.norm() <= kMaxPlacement)) {
    fail_parameter(owner, field, to_text(p.eval()),
                   "finite and at most " + to_text(kMaxPlacement) + " m from the origin");
  }
}

/// Positive definite in the sense x^T M x > 0 for all x != 0, i.e. the symmetric part of M has
/// only positive eigenvalues; the message reports the smallest one.
template <int N>
void require_positive_definite(const std::string& owner, const std::string& field,
                               const Eigen::Matrix<double, N, N>& m) {
  require_finite(owner, field, m);
  const Eigen::Matrix<double, N, N> sym = 0.5 * (m + m.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(sym, Eigen::EigenvaluesOnly);
  const double smallest = eig.eigenvalues().minCoeff();
  if (!(smallest > 0.0)) {
    fail_parameter(
        owner, field, to_text(m),
        "positive definite; the smallest eigenvalue of its symmetric part is " + to_text(smallest));
  }
}

}  // namespace amppi::detail
