// Parameter initialisers (REFERENCE.md section 1). Each writes into a weight matrix of shape
// out x in (our Linear layout, the transpose of flax's kernel) and draws only from the Rng given.
#pragma once

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// How a Linear layer's weight is initialised; biases always start at zero.
struct Init {
  enum class Kind { kOrthogonal, kTruncatedHeNormal, kZeros };
  Kind kind = Kind::kOrthogonal;
  double gain = 1.0;  // orthogonal only

  static Init orthogonal(double gain = 1.0) { return {Kind::kOrthogonal, gain}; }
  static Init truncated_he_normal() { return {Kind::kTruncatedHeNormal, 1.0}; }
  static Init zeros() { return {Kind::kZeros, 0.0}; }
};

// Orthogonal initialisation: a Gaussian matrix's QR factor with the signs fixed by diag(R), scaled
// by `gain`. The rows are orthonormal when out <= in, the columns when out >= in.
template <typename Derived>
void init_orthogonal(Eigen::MatrixBase<Derived>& w, Rng& rng, double gain = 1.0) {
  using S = typename Derived::Scalar;
  const Index rows = w.rows(), cols = w.cols();
  if (rows == 0 || cols == 0) return;
  const Index n = std::max(rows, cols), m = std::min(rows, cols);
  Eigen::MatrixXd gaussian(n, m);
  fill_standard_normal(gaussian, rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(gaussian);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, m);
  const Eigen::MatrixXd r =
      qr.matrixQR().topLeftCorner(m, m).template triangularView<Eigen::Upper>();
  for (Index k = 0; k < m; ++k)
    if (r(k, k) < 0) q.col(k) = -q.col(k);
  if (rows >= cols)
    w = (gain * q).template cast<S>();
  else
    w = (gain * q.transpose()).template cast<S>();
}

// The standard deviation of a standard normal truncated to [-2, 2].
inline constexpr double kTruncatedNormalStd = 0.87962566103423978;

// He-normal, truncated: draws from a standard normal truncated to [-2, 2] (by rejection), rescaled
// so the standard deviation is sqrt(2 / fan_in), as flax's variance_scaling(2, fan_in,
// truncated_normal). Every value lies within 2 * sqrt(2 / fan_in) / kTruncatedNormalStd.
template <typename Derived>
void init_truncated_he_normal(Eigen::MatrixBase<Derived>& w, Rng& rng, Index fan_in) {
  using S = typename Derived::Scalar;
  if (fan_in <= 0) throw std::invalid_argument("init_truncated_he_normal: fan_in must be positive");
  const double scale = std::sqrt(2.0 / static_cast<double>(fan_in)) / kTruncatedNormalStd;
  for (Index j = 0; j < w.cols(); ++j)
    for (Index i = 0; i < w.rows(); ++i) {
      double z;
      do z = standard_normal(rng);
      while (z < -2.0 || z > 2.0);
      w(i, j) = static_cast<S>(z * scale);
    }
}

// Applies `init` to a weight of shape out x in.
template <typename Derived>
void apply_init(const Init& init, Eigen::MatrixBase<Derived>& w, Rng& rng) {
  switch (init.kind) {
    case Init::Kind::kOrthogonal:
      init_orthogonal(w, rng, init.gain);
      return;
    case Init::Kind::kTruncatedHeNormal:
      init_truncated_he_normal(w, rng, w.cols());
      return;
    case Init::Kind::kZeros:
      w.setZero();
      return;
  }
}

}  // namespace simba
