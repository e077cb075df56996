// Plasticity metrics of a feature matrix (paper appendix D): dormant ratio, stable rank and mean L2
// feature norm. Every function takes features x batch (one column per sample, the layout of every
// simba layer's output) of any floating scalar type, and computes in double.
#pragma once

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

namespace detail {

template <typename Derived>
Matrix<double> checked_features(const Eigen::MatrixBase<Derived>& features, const char* where) {
  require(features.rows() > 0 && features.cols() > 0, where,
          "feature matrix must be non-empty, got " + std::to_string(features.rows()) + "x" +
              std::to_string(features.cols()));
  Matrix<double> f = features.template cast<double>();
  require(f.allFinite(), where, "feature matrix has a non-finite entry");
  return f;
}

}  // namespace detail

// Number of dormant units (Sokar et al. 2023, as SimBa's implementation computes it). Unit i's
// score is its mean absolute activation over the batch divided by the average of that over all
// units of the layer; the unit is dormant when the score is at most tau. With tau = 0 this counts
// units that are exactly zero on every sample (dead ReLUs). If every unit is zero, all are dormant.
// The default tau = 0.1 is the SimBa implementation's (scale_rl/networks/metrics.py); the paper
// states "activation norm below a small threshold" without a value.
template <typename Derived>
Index dormant_count(const Eigen::MatrixBase<Derived>& features, double tau = 0.1) {
  require(tau >= 0 && std::isfinite(tau), "dormant_count", "tau must be finite and >= 0");
  const Matrix<double> f = detail::checked_features(features, "dormant_count");
  const Vector<double> score = f.cwiseAbs().rowwise().mean();
  const double layer_mean = score.mean();
  if (layer_mean == 0) return f.rows();
  return (score.array() / layer_mean <= tau).count();
}

// Share of dormant units, dormant_count / number of units, in [0, 1].
template <typename Derived>
double dormant_ratio(const Eigen::MatrixBase<Derived>& features, double tau = 0.1) {
  return static_cast<double>(dormant_count(features, tau)) / static_cast<double>(features.rows());
}

namespace detail {

// Singular values of f, largest first: the square roots of the eigenvalues of the smaller Gram
// matrix (f^T f or f f^T, min(rows, cols) square), values only. Against Eigen's BDCSVD this is
// about 9 times faster to run (512 x 256: 0.016 s against 0.144 s) and 2.7 times cheaper to compile
// (26 s against 71 s of CPU at -O2), measured on the 2-core Intel Xeon @ 2.00 GHz. The price is
// accuracy for the smallest values: an eigenvalue of the Gram matrix is exact to about
// eps * sigma_max^2, so a singular value is exact to about eps * sigma_max^2 / sigma, and one below
// about 1e-8 * sigma_max is not resolved (it comes out as at most ~1.5e-8 * sigma_max, never
// negative). The metrics built on it (srank, stable_rank with tau well above that) do not see the
// difference. A template, so that header-only users compile it only where it is called, declared
// `extern template` in the compiled mode, which builds it once (src/compiled_svd.cpp). Plain is
// always Matrix<double>.
template <typename Plain>
Vector<double> singular_values_of(const Plain& f) {
  static_assert(std::is_same<Plain, Matrix<double>>::value, "singular_values_of: Matrix<double>");
  Matrix<double> gram(std::min(f.rows(), f.cols()), std::min(f.rows(), f.cols()));
  if (f.rows() <= f.cols())
    gram.noalias() = f * f.transpose();
  else
    gram.noalias() = f.transpose() * f;
  const Eigen::SelfAdjointEigenSolver<Matrix<double>> eigen(gram, Eigen::EigenvaluesOnly);
  // Ascending eigenvalues; rounding can make a zero one slightly negative.
  return eigen.eigenvalues().reverse().cwiseMax(0.0).cwiseSqrt();
}

#ifdef SIMBA_COMPILED_LIBRARY
extern template Vector<double> singular_values_of<Matrix<double>>(const Matrix<double>&);
#endif

}  // namespace detail

// Singular values of the feature matrix, largest first.
template <typename Derived>
Vector<double> feature_singular_values(const Eigen::MatrixBase<Derived>& features) {
  return detail::singular_values_of(detail::checked_features(features, "feature_singular_values"));
}

// The paper's stable rank, as appendix D writes it: the number of singular values of the feature
// matrix above tau. The paper gives no value for tau, so the caller chooses.
template <typename Derived>
Index stable_rank(const Eigen::MatrixBase<Derived>& features, double tau) {
  require(tau >= 0 && std::isfinite(tau), "stable_rank", "tau must be finite and >= 0");
  return (feature_singular_values(features).array() > tau).count();
}

// srank_delta of Kumar et al. (2021), which the paper cites for the metric (via DR3, Kumar et al.
// 2022): the smallest k whose k largest singular values hold at least (1 - delta) of their sum.
// Scale-free, so it needs no threshold; 0 for an all-zero matrix.
template <typename Derived>
Index srank(const Eigen::MatrixBase<Derived>& features, double delta = 0.01) {
  require(delta >= 0 && delta < 1, "srank", "delta must be in [0, 1)");
  const Vector<double> sigma = feature_singular_values(features);
  const double target = (1.0 - delta) * sigma.sum();
  double cumulative = 0;
  Index k = 0;
  while (k < sigma.size() && cumulative < target) cumulative += sigma(k++);
  return k;
}

// Mean over samples of the L2 norm of each sample's feature vector (column).
template <typename Derived>
double feature_norm(const Eigen::MatrixBase<Derived>& features) {
  return detail::checked_features(features, "feature_norm").colwise().norm().mean();
}

// Thresholds for plasticity_metrics.
struct PlasticityOptions {
  double dormant_tau = 0.1;   // dormant_count's tau
  double srank_delta = 0.01;  // srank's delta
};

// The three metrics of one feature matrix.
struct PlasticityMetrics {
  double dormant_ratio = 0;
  Index srank = 0;
  double feature_norm = 0;
};

template <typename Derived>
PlasticityMetrics plasticity_metrics(const Eigen::MatrixBase<Derived>& features,
                                     const PlasticityOptions& options = {}) {
  PlasticityMetrics m;
  m.dormant_ratio = dormant_ratio(features, options.dormant_tau);
  m.srank = srank(features, options.srank_delta);
  m.feature_norm = feature_norm(features);
  return m;
}

}  // namespace simba
