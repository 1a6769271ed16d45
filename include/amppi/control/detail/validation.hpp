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

template <class Derived>
void require_finite(const std::string& owner, const std::string& field,
                    const Eigen::MatrixBase<Derived>& m) {
  if (!m.allFinite()) fail_parameter(owner, field, to_text(m.eval()), "finite");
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
