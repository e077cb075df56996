// SimbaV2's distributional critic output: logits over a fixed support, their log-softmax and the
// expected value (docs/conventions.md#categorical-value-head-and-projection).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/v2/categorical_cross_entropy.hpp"
#include "simba/v2/hyper_head_branch.hpp"

namespace simba {

// The reference's support: 101 atoms evenly spaced on [-5, 5].
struct CategoricalSupport {
  Index atoms = 101;
  double min = -5.0;
  double max = 5.0;
};

// logits = HyperHeadBranch(input_dim, input_dim, atoms)(z), log_p = log_softmax(logits) per
// column, p = exp(log_p), Q = sum_j p_j support_j with support = linspace(min, max, atoms).
//   Parameters: `<name>.w1.weight`, `<name>.scaler.value`, `<name>.w2.weight`, `<name>.bias`.
//   forward(Z: input_dim x B) -> log_p: atoms x B (for the cross-entropy loss), keeping p and Q
//   (probs(), q(): 1 x B) of the same call; predict(Z) -> log_p, predict_q(Z) -> Q without caches.
//   backward(dLogP: atoms x B[, dQ: 1 x B]) -> dZ: input_dim x B for a loss with those gradients
//   wrt the last forward's log_p and Q (dQ flows in as dLogP_j += dQ p_j support_j), adding
//   parameter gradients unless kInputOnly. project() re-normalises the branch's HyperDense rows.
// Meets the layer shape (layers/layer.hpp), its output being log_p. Needs atoms >= 2, min < max.
template <typename Scalar>
class HyperCategoricalValueHead {
 public:
  using scalar_type = Scalar;

  HyperCategoricalValueHead(ParameterStore<Scalar>& store, std::string name, Index input_dim,
                            CategoricalSupport support = {})
      : name_(std::move(name)),
        label_("HyperCategoricalValueHead '" + name_ + "'"),
        support_(checked_support(label_, support)),
        branch_(store, name_, input_dim, input_dim, support.atoms) {}

  Index input_dim() const { return branch_.input_dim(); }
  Index output_dim() const { return branch_.output_dim(); }
  Index atoms() const { return branch_.output_dim(); }
  const std::string& name() const { return name_; }
  // The atoms' values, atoms x 1.
  const Vector<Scalar>& support() const { return support_; }

  void reset_parameters(Rng& rng) { branch_.reset_parameters(rng); }
  void project() { branch_.project(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    const Matrix<Scalar>& logits = branch_.forward(z);
    log_probs_.resize(atoms(), z.cols());
    probs_.resize(atoms(), z.cols());
    q_.resize(1, z.cols());
    distribution(logits, log_probs_, probs_, q_);
    return log_probs_;
  }

  const Matrix<Scalar>& log_probs() const { return log_probs_; }
  // The logits (atoms x B) of the last forward, before the log-softmax.
  const Matrix<Scalar>& logits() const { return branch_.output(); }
  // The output branch (`<name>.w1.weight`, `<name>.scaler.value`, `<name>.w2.weight`,
  // `<name>.bias`).
  HyperHeadBranch<Scalar>& branch() { return branch_; }
  const HyperHeadBranch<Scalar>& branch() const { return branch_; }
  const Matrix<Scalar>& probs() const { return probs_; }
  const Matrix<Scalar>& q() const { return q_; }

  // log_p without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    const Matrix<Scalar> logits = branch_.predict(z);
    Matrix<Scalar> log_p(atoms(), z.cols()), p(atoms(), z.cols()), q(1, z.cols());
    distribution(logits, log_p, p, q);
    return log_p;
  }
  // Q without caches; safe to call from several threads.
  Matrix<Scalar> predict_q(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    const Matrix<Scalar> logits = branch_.predict(z);
    Matrix<Scalar> log_p(atoms(), z.cols()), p(atoms(), z.cols()), q(1, z.cols());
    distribution(logits, log_p, p, q);
    return q;
  }

  // predict's result (log_p) in buffers owned by the head, apart from forward's caches; Q of the
  // same call in inferred_q() (predict_q's bits). Resized only when the batch changes, so a
  // steady-state call allocates nothing; not thread-safe; valid until the next infer().
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    const Matrix<Scalar>& logits = branch_.infer(z);
    inference_log_p_.resize(atoms(), z.cols());
    inference_p_.resize(atoms(), z.cols());
    inference_q_.resize(1, z.cols());
    distribution(logits, inference_log_p_, inference_p_, inference_q_);
    return inference_log_p_;
  }
  const Matrix<Scalar>& inferred_q() const { return inference_q_; }

  // The gradient wrt log_p only (the layer shape's backward).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_log_probs,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "log-prob gradient", d_log_probs, atoms(), log_probs_.cols());
    d_logits_ = d_log_probs;
    return backward_logits(mode);
  }

  // With g = dLogP + dQ p .* support per column: dlogits = g - p sum(g) (log-softmax's Jacobian).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_log_probs,
                                 const ConstMatrixRef<Scalar>& d_q,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "log-prob gradient", d_log_probs, atoms(), log_probs_.cols());
    require_shape(label_, "Q gradient", d_q, 1, log_probs_.cols());
    d_logits_.resize(atoms(), d_q.cols());
    for (Index j = 0; j < d_q.cols(); ++j)
      d_logits_.col(j) = d_log_probs.col(j) + d_q(0, j) * probs_.col(j).cwiseProduct(support_);
    return backward_logits(mode);
  }

 private:
  static Vector<Scalar> checked_support(const std::string& label, const CategoricalSupport& s) {
    require(s.atoms >= 2, label, "the support needs at least 2 atoms");
    require(std::isfinite(s.min) && std::isfinite(s.max) && s.min < s.max, label,
            "the support's bounds must be finite with min < max");
    Vector<Scalar> values(s.atoms);
    const double step = (s.max - s.min) / static_cast<double>(s.atoms - 1);
    for (Index j = 0; j < s.atoms; ++j)
      values(j) =
          static_cast<Scalar>(j + 1 == s.atoms ? s.max : s.min + step * static_cast<double>(j));
    return values;
  }

  // d_logits_ holds the gradient wrt log_p; turns it into the one wrt the logits and goes on.
  const Matrix<Scalar>& backward_logits(GradMode mode) {
    log_softmax_backward<Scalar>(probs_, d_logits_);
    return branch_.backward(d_logits_, mode);
  }

  // The head's maths, shared by forward, the predicts and infer; outputs sized by the caller:
  // log_p and p by log_softmax_columns, then Q per column.
  void distribution(const Matrix<Scalar>& logits, Matrix<Scalar>& log_p, Matrix<Scalar>& p,
                    Matrix<Scalar>& q) const {
    log_softmax_columns<Scalar>(logits, log_p, p);
    for (Index j = 0; j < logits.cols(); ++j) q(0, j) = p.col(j).dot(support_);
  }

  std::string name_;
  std::string label_;
  Vector<Scalar> support_;
  HyperHeadBranch<Scalar> branch_;
  Matrix<Scalar> log_probs_, probs_, q_, d_logits_;
  Matrix<Scalar> inference_log_p_, inference_p_, inference_q_;  // infer()'s, apart from forward's
};

static_assert(is_layer_v<HyperCategoricalValueHead<float>> &&
              is_layer_v<HyperCategoricalValueHead<double>>);

}  // namespace simba
