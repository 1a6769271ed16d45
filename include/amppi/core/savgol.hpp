// Savitzky-Golay smoothing of a sequence: least-squares polynomial fits over a sliding window,
// used to smooth the solver's mean input sequence.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace amppi {

/// Savitzky-Golay filter of odd window W and polynomial order p < W.
///
/// Interior points take the value at the centre of the order-p least-squares fit over the W
/// points around them; the first and last (W-1)/2 points take the value of the fit over the
/// first or last W points at their own position, so the ends are not shifted towards the
/// inside (the "interp" mode of scipy.signal.savgol_filter). Order 0 is a moving average.
class SavitzkyGolay {
 public:
  SavitzkyGolay() = default;

  /// Precomputes the W x W fit coefficients. Throws std::invalid_argument unless `window` is odd
  /// and positive and 0 <= `order` < `window`.
  SavitzkyGolay(int window, int order) : window_(window), order_(order) {
    if (window < 1 || window % 2 == 0) {
      throw std::invalid_argument("amppi::SavitzkyGolay: window = " + std::to_string(window) +
                                  " (it should be odd and positive)");
    }
    if (order < 0 || order >= window) {
      throw std::invalid_argument("amppi::SavitzkyGolay: order = " + std::to_string(order) +
                                  " (it should be in [0, window))");
    }
    // Vandermonde matrix of the window positions: V(i, j) = (i - h)^j.
    const int h = window / 2;
    Eigen::MatrixXd vandermonde(window, order + 1);
    for (int i = 0; i < window; ++i) {
      double power = 1.0;
      for (int j = 0; j <= order; ++j) {
        vandermonde(i, j) = power;
        power *= static_cast<double>(i - h);
      }
    }
    // Row r of the hat matrix V (V^T V)^-1 V^T gives the fitted value at position r.
    const Eigen::MatrixXd pinv = vandermonde.colPivHouseholderQr().solve(
        Eigen::MatrixXd::Identity(window, window));
    coefficients_ = vandermonde * pinv;
  }

  [[nodiscard]] int window() const noexcept { return window_; }  ///< Window W (points).
  [[nodiscard]] int order() const noexcept { return order_; }    ///< Polynomial order p.
  /// False for W = 1 (the default filter): smooth() then copies.
  [[nodiscard]] bool enabled() const noexcept { return window_ > 1; }

  /// Writes the smoothed sequence x into out[first, n), n = x.size() >= window; out has n
  /// elements, must not alias x, and keeps its entries before `first`. The filter reads the
  /// whole of x, so entries before `first` still shape the ones after it. Works for any
  /// Eigen vector type.
  template <class Vector>
  void smooth(const std::vector<Vector>& x, std::vector<Vector>& out, std::size_t first) const {
    const std::size_t n = x.size();
    if (!enabled() || n == 0) {
      for (std::size_t i = first; i < n; ++i) out[i] = x[i];
      return;
    }
    const auto w = static_cast<std::size_t>(window_);
    if (n < w) {
      throw std::invalid_argument("amppi::SavitzkyGolay: sequence of " + std::to_string(n) +
                                  " points is shorter than the window " + std::to_string(w));
    }
    const std::size_t h = w / 2;
    for (std::size_t i = first; i < n; ++i) {
      std::size_t begin;
      std::size_t row;
      if (i < h) {
        begin = 0;
        row = i;
      } else if (i + h >= n) {
        begin = n - w;
        row = i - begin;
      } else {
        begin = i - h;
        row = h;
      }
      Vector acc = coefficients_(static_cast<Eigen::Index>(row), 0) * x[begin];
      for (std::size_t j = 1; j < w; ++j) {
        acc += coefficients_(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(j)) *
               x[begin + j];
      }
      out[i] = acc;
    }
  }

 private:
  int window_ = 1;
  int order_ = 0;
  Eigen::MatrixXd coefficients_;  // W x W
};

}  // namespace amppi
