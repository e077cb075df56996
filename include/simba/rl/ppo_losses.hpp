// PPO's losses as free functions with their gradients, for an update of one's own: what
// Ppo::minibatch_loss computes, written once here and called by it. Rows are 1 x M (one column per
// sample of the minibatch); nothing is allocated once the outputs have their shapes.
//
//   normalize_advantages   (A - mean A) / (std A + 1e-8), the unbiased std, when M > 1
//   ppo_clipped_surrogate  -mean_j min(r_j A_j, clip(r_j, 1 - e, 1 + e) A_j), r = exp(log pi -
//   old),
//                          with d/d log pi, the clip fraction and the k3 KL estimate
//   ppo_value_loss         0.5 mean((V - R)^2), or with value clipping, with d/dV
//   mean_bound_loss        k mean_j sum_i max(|mean_ij| - 1, 0)^2, adding d/d mean
// The formulas are docs/conventions.md#ppo's.
#pragma once

#include <algorithm>
#include <cmath>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

// out (1 x M) = the advantages normalised over the minibatch, (A - mu) / (sigma + 1e-8) with mu
// their mean and sigma their unbiased standard deviation, when M > 1; a copy of them when M == 1
// (no spread to divide by).
template <typename Scalar>
void normalize_advantages(const ConstMatrixRef<Scalar>& advantage, Matrix<Scalar>& out) {
  const Index m = advantage.cols();
  require_shape("normalize_advantages", "advantage", advantage, 1, m);
  out = advantage;
  if (m < 2) return;
  const Scalar mu = out.mean();
  const Scalar var = (out.array() - mu).square().sum() / static_cast<Scalar>(m - 1);
  out.array() = (out.array() - mu) / (std::sqrt(var) + Scalar(1e-8));
}

// What ppo_clipped_surrogate measured.
struct PpoSurrogate {
  double loss = 0;           // -mean_j min(r_j A_j, clip(r_j) A_j)
  double clip_fraction = 0;  // fraction of samples whose ratio lies outside [1 - e, 1 + e]
  double approx_kl = 0;      // mean((r - 1) - log r), the k3 estimator of KL(old, new)
};

// PPO's clipped surrogate on 1 x M rows: log_prob the current policy's log-density of the taken
// actions, old_log_prob the one recorded at collection, advantage (already normalised if wanted),
// clip_range e > 0. d_log_prob (1 x M, resized), when given, receives the loss's gradient wrt
// log_prob: -A_j r_j / M where the unclipped term r_j A_j is the minimum (ties included), 0 where
// the clipped one is (it does not depend on log_prob). The sums are in double.
template <typename Scalar>
PpoSurrogate ppo_clipped_surrogate(const ConstMatrixRef<Scalar>& log_prob,
                                   const ConstMatrixRef<Scalar>& old_log_prob,
                                   const ConstMatrixRef<Scalar>& advantage, double clip_range,
                                   Matrix<Scalar>* d_log_prob = nullptr) {
  const Index m = log_prob.cols();
  const char* where = "ppo_clipped_surrogate";
  require_shape(where, "log_prob", log_prob, 1, m);
  require_shape(where, "old_log_prob", old_log_prob, 1, m);
  require_shape(where, "advantage", advantage, 1, m);
  require(m > 0, where, "an empty batch");
  if (d_log_prob) d_log_prob->resize(1, m);
  const auto lo = static_cast<Scalar>(1.0 - clip_range);
  const auto hi = static_cast<Scalar>(1.0 + clip_range);
  const Scalar inv_m = Scalar(1) / static_cast<Scalar>(m);
  double surrogate = 0, kl = 0;
  Index clipped = 0;
  for (Index j = 0; j < m; ++j) {
    const Scalar log_ratio = log_prob(0, j) - old_log_prob(0, j);
    const Scalar ratio = std::exp(log_ratio);
    const Scalar a = advantage(0, j);
    const Scalar s1 = ratio * a, s2 = std::min(std::max(ratio, lo), hi) * a;
    surrogate += static_cast<double>(std::min(s1, s2));
    if (d_log_prob) (*d_log_prob)(0, j) = s1 <= s2 ? -a * ratio * inv_m : Scalar(0);
    if (ratio < lo || ratio > hi) ++clipped;
    kl += static_cast<double>((ratio - Scalar(1)) - log_ratio);
  }
  PpoSurrogate out;
  out.loss = -surrogate / static_cast<double>(m);
  out.clip_fraction = static_cast<double>(clipped) / static_cast<double>(m);
  out.approx_kl = kl / static_cast<double>(m);
  return out;
}

// The value loss 0.5 mean_j (V_j - R_j)^2 on 1 x M rows (value the network's new estimates,
// returns the targets), or with value_clip c > 0 the clipped form
// 0.5 mean_j max((V_j - R_j)^2, (V_old_j + clip(V_j - V_old_j, -c, c) - R_j)^2). d_value (1 x M,
// resized), when given, receives the gradient wrt value: (V - R) / M, or where the clipped term is
// strictly larger its gradient: 0 where the clip holds (|V - V_old| >= c), else (V_old + dV - R) /
// M (equal to (V - R) / M but for rounding). old_value is read only with value clipping. The sum is
// in double.
template <typename Scalar>
double ppo_value_loss(const ConstMatrixRef<Scalar>& value, const ConstMatrixRef<Scalar>& returns,
                      const ConstMatrixRef<Scalar>& old_value, double value_clip,
                      Matrix<Scalar>* d_value = nullptr) {
  const Index m = value.cols();
  const char* where = "ppo_value_loss";
  require_shape(where, "value", value, 1, m);
  require_shape(where, "returns", returns, 1, m);
  require_shape(where, "old_value", old_value, 1, m);
  require(m > 0, where, "an empty batch");
  if (d_value) d_value->resize(1, m);
  const auto c = static_cast<Scalar>(value_clip);
  const Scalar inv_m = Scalar(1) / static_cast<Scalar>(m);
  double total = 0;
  for (Index j = 0; j < m; ++j) {
    const Scalar e1 = value(0, j) - returns(0, j);
    Scalar grad = e1;
    Scalar sq = e1 * e1;
    if (value_clip > 0) {
      const Scalar dv = value(0, j) - old_value(0, j);
      const Scalar e2 = old_value(0, j) + std::min(std::max(dv, -c), c) - returns(0, j);
      if (e2 * e2 > sq) {
        sq = e2 * e2;
        grad = (dv > -c && dv < c) ? e2 : Scalar(0);
      }
    }
    total += static_cast<double>(sq);
    if (d_value) (*d_value)(0, j) = grad * inv_m;
  }
  return 0.5 * total / static_cast<double>(m);
}

// The bound loss on a Gaussian policy's means (A x M): coef * sum_ij max(|mean_ij| - 1, 0)^2 / M,
// 0 when coef is 0. d_mean (A x M), when given, has the gradient ADDED to it:
// 2 coef / M * max(|mean| - 1, 0) * sign(mean). A contiguous mean (a network's output) is summed
// as Eigen sums a Matrix (vectorised), so the loss has the bits of the same expression on the
// network's own output.
template <typename Scalar>
double mean_bound_loss(const ConstMatrixRef<Scalar>& mean, double coef,
                       Matrix<Scalar>* d_mean = nullptr) {
  const Index m = mean.cols();
  require(m > 0, "mean_bound_loss", "an empty batch");
  if (d_mean)
    require_shape("mean_bound_loss", "mean gradient", d_mean->rows(), d_mean->cols(), mean.rows(),
                  m);
  if (!(coef > 0)) return 0;
  const auto k = static_cast<Scalar>(coef);
  const auto excess = (mean.array().abs() - Scalar(1)).max(Scalar(0));
  Scalar sum = 0;
  if (mean.outerStride() == mean.rows()) {
    const Eigen::Map<const Eigen::Array<Scalar, Eigen::Dynamic, Eigen::Dynamic>> flat(
        mean.data(), mean.rows(), m);
    sum = k * (flat.abs() - Scalar(1)).max(Scalar(0)).square().sum();
  } else {
    sum = k * excess.square().sum();
  }
  if (d_mean) {
    const Scalar inv_m = Scalar(1) / static_cast<Scalar>(m);
    d_mean->array() += Scalar(2) * k * inv_m * excess * mean.array().sign();
  }
  return static_cast<double>(sum) / static_cast<double>(m);
}

}  // namespace simba
