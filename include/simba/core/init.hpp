// Parameter initialisers (docs/conventions.md#initialisation). Each writes into a weight matrix of
// shape out x in (our Linear layout, the transpose of flax's kernel) and draws only from the Rng
// given.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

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

namespace detail {

// The thin Q factor (n x m, n >= m, column-major in `q`) of the n x m matrix `a` (column-major,
// overwritten), with the signs chosen so that R's diagonal is non-negative: the unique QR
// factorisation of a full-rank matrix. Householder reflections in plain loops: this runs once per
// layer at initialisation, and Eigen's blocked QR would cost every file that includes a layer
// several seconds of compile time (the double-precision GEMM and triangular kernels it pulls in).
inline void thin_q_with_positive_r(std::vector<double>& a, Index n, Index m,
                                   std::vector<double>& q) {
  const auto at = [n](std::vector<double>& x, Index i, Index j) -> double& {
    return x[static_cast<std::size_t>(i + j * n)];
  };
  std::vector<double> reflectors(static_cast<std::size_t>(n * m), 0.0);
  std::vector<double> r_diagonal(static_cast<std::size_t>(m), 0.0);
  for (Index k = 0; k < m; ++k) {
    double norm2 = 0.0;
    for (Index i = k; i < n; ++i) norm2 += at(a, i, k) * at(a, i, k);
    const double norm = std::sqrt(norm2);
    if (norm == 0.0) continue;                            // a zero column: H_k = I, R_kk = 0
    const double alpha = at(a, k, k) > 0 ? -norm : norm;  // avoids cancellation in v_k
    // v = x - alpha e_k, normalised; H_k = I - 2 v v^T maps x to alpha e_k.
    double v_norm2 = norm2 - at(a, k, k) * at(a, k, k);
    const double v0 = at(a, k, k) - alpha;
    v_norm2 += v0 * v0;
    const double inv_v_norm = 1.0 / std::sqrt(v_norm2);
    at(reflectors, k, k) = v0 * inv_v_norm;
    for (Index i = k + 1; i < n; ++i) at(reflectors, i, k) = at(a, i, k) * inv_v_norm;
    for (Index j = k; j < m; ++j) {
      double dot = 0.0;
      for (Index i = k; i < n; ++i) dot += at(reflectors, i, k) * at(a, i, j);
      for (Index i = k; i < n; ++i) at(a, i, j) -= 2.0 * dot * at(reflectors, i, k);
    }
    r_diagonal[static_cast<std::size_t>(k)] = at(a, k, k);
  }
  // Q = H_0 H_1 ... H_{m-1} I[:, :m], applied from the last reflection to the first.
  q.assign(static_cast<std::size_t>(n * m), 0.0);
  for (Index k = 0; k < m; ++k) at(q, k, k) = 1.0;
  for (Index k = m; k-- > 0;)
    for (Index j = 0; j < m; ++j) {
      double dot = 0.0;
      for (Index i = k; i < n; ++i) dot += at(reflectors, i, k) * at(q, i, j);
      for (Index i = k; i < n; ++i) at(q, i, j) -= 2.0 * dot * at(reflectors, i, k);
    }
  for (Index k = 0; k < m; ++k)
    if (r_diagonal[static_cast<std::size_t>(k)] < 0)
      for (Index i = 0; i < n; ++i) at(q, i, k) = -at(q, i, k);
}

}  // namespace detail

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
  std::vector<double> a(gaussian.data(), gaussian.data() + gaussian.size()), q;
  detail::thin_q_with_positive_r(a, n, m, q);
  for (Index j = 0; j < m; ++j)
    for (Index i = 0; i < n; ++i) {
      const S value = static_cast<S>(gain * q[static_cast<std::size_t>(i + j * n)]);
      if (rows >= cols)
        w(i, j) = value;
      else
        w(j, i) = value;
    }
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
