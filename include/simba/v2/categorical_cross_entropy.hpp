// The categorical cross-entropy of SimbaV2's distributional critic, on log-probabilities or on
// logits, with its gradients, and the column-wise log-softmax between the two (written once here:
// HyperCategoricalValueHead computes its distribution and its backward with these functions).
// Matrices are atoms x B, one column per sample; outputs are resized to that shape (no allocation
// once they have it).
//
//   log_softmax_columns               log_p = logits - logsumexp(logits) per column, p = exp(log_p)
//   log_softmax_backward              a gradient wrt log_p turned into the one wrt the logits
//   categorical_cross_entropy         -mean_j sum_i t_ij log_p_ij, with d/d log_p = -t / B
//   categorical_cross_entropy_logits  the same on logits, with d/d logits = (p sum_i t_i - t) / B
#pragma once

#include <cmath>

#include "simba/core/error.hpp"
#include "simba/core/types.hpp"

namespace simba {

// Per column j: log_p(:, j) = logits(:, j) - (m + log(sum_i exp(logits(i, j) - m))), m the
// column's maximum (no overflow for any finite logits), and p = exp(log_p). log_p and p are
// resized to the logits' shape and must not alias them.
template <typename Scalar>
void log_softmax_columns(const ConstMatrixRef<Scalar>& logits, Matrix<Scalar>& log_p,
                         Matrix<Scalar>& p) {
  log_p.resize(logits.rows(), logits.cols());
  p.resize(logits.rows(), logits.cols());
  for (Index j = 0; j < logits.cols(); ++j) {
    const Scalar m = logits.col(j).maxCoeff();
    const Scalar lse = m + std::log((logits.col(j).array() - m).exp().sum());
    log_p.col(j) = logits.col(j).array() - lse;
    p.col(j) = log_p.col(j).array().exp().matrix();
  }
}

// The backward of log_softmax_columns in place: d holds a loss's gradient g wrt log_p (atoms x B)
// and receives the one wrt the logits, d(:, j) = g(:, j) - p(:, j) sum_i g(i, j) (the log-softmax's
// Jacobian), p the probabilities of the forward.
template <typename Scalar>
void log_softmax_backward(const ConstMatrixRef<Scalar>& probs, Eigen::Ref<Matrix<Scalar>> d) {
  require_shape("log_softmax_backward", "gradient", d.rows(), d.cols(), probs.rows(), probs.cols());
  for (Index j = 0; j < d.cols(); ++j) {
    const Scalar total = d.col(j).sum();
    d.col(j) -= total * probs.col(j);
  }
}

// The cross-entropy -mean_j sum_i target(i, j) * log_probs(i, j) of SimbaV2's critic loss,
// accumulated in double. With d_log_probs, writes its gradient wrt log_probs, -target / B (the
// target a constant), in Scalar. Throws std::invalid_argument for unequal shapes or no column.
template <typename Scalar>
double categorical_cross_entropy(const ConstMatrixRef<Scalar>& target,
                                 const ConstMatrixRef<Scalar>& log_probs,
                                 Matrix<Scalar>* d_log_probs = nullptr) {
  require_shape("categorical_cross_entropy", "log-probabilities", log_probs, target.rows(),
                target.cols());
  require(target.cols() > 0, "categorical_cross_entropy", "empty batch");
  double total = 0;
  for (Index j = 0; j < target.cols(); ++j)
    for (Index i = 0; i < target.rows(); ++i)
      total -= static_cast<double>(target(i, j)) * static_cast<double>(log_probs(i, j));
  if (d_log_probs) *d_log_probs = target * (Scalar(-1) / static_cast<Scalar>(target.cols()));
  return total / static_cast<double>(target.cols());
}

// The same cross-entropy on logits: log_softmax_columns(logits) into the caller's log_probs and
// probs (resized; kept for inspection), then categorical_cross_entropy. With d_logits, writes the
// gradient wrt the logits, (p(:, j) sum_i target(i, j) - target(:, j)) / B, computed as the
// critic head's backward computes it from categorical_cross_entropy's gradient (so the bits are
// those the head hands to its last layer).
template <typename Scalar>
double categorical_cross_entropy_logits(const ConstMatrixRef<Scalar>& target,
                                        const ConstMatrixRef<Scalar>& logits,
                                        Matrix<Scalar>& log_probs, Matrix<Scalar>& probs,
                                        Matrix<Scalar>* d_logits = nullptr) {
  require_shape("categorical_cross_entropy_logits", "logits", logits, target.rows(), target.cols());
  log_softmax_columns<Scalar>(logits, log_probs, probs);
  const double loss = categorical_cross_entropy<Scalar>(target, log_probs, d_logits);
  if (d_logits) log_softmax_backward<Scalar>(probs, *d_logits);
  return loss;
}

}  // namespace simba
