// SimbaV2's actor output: a tanh-squashed diagonal Gaussian whose mean and log-std come from two
// HyperHeadBranch (docs/conventions.md#simbav2-heads).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/models/squashed_gaussian.hpp"
#include "simba/v2/hyper_head_branch.hpp"

namespace simba {

// mean = W2 (s .* (W1 z)) + b, raw from a second branch of the same shape (W1', s', W2', b'),
// both HyperHeadBranch(input_dim, input_dim, A); then as TanhGaussianHead (the same code,
// models/squashed_gaussian.hpp): log_std = -10 + 12 * 0.5 * (1 + tanh(raw)) in [-10, 2],
// x = mean + std .* noise, action = tanh(x), the log-density computed on the kept x.
//   Parameters: `<name>.mean.*` and `<name>.log_std.*` (w1.weight, scaler.value, w2.weight, bias).
//   forward(Z: input_dim x B, noise: A x B) -> action: A x B, caching what backward needs;
//   log_prob(), mean(), log_std() then refer to that forward.
//   backward(dAction: A x B, dLogProb: 1 x B) -> dZ: input_dim x B, adding parameter gradients
//   unless kInputOnly. project() re-normalises the four HyperDense layers' rows.
// Constructed like a layer; not a layer itself, as forward takes the noise and backward two
// upstream gradients. Movable, not copyable.
template <typename Scalar>
class HyperTanhGaussianHead {
 public:
  using scalar_type = Scalar;
  using Sample = TanhGaussianSample<Scalar>;

  static constexpr double kLogStdMin = -10.0;
  static constexpr double kLogStdMax = 2.0;

  HyperTanhGaussianHead(ParameterStore<Scalar>& store, const std::string& name, Index input_dim,
                        Index action_dim)
      : name_(name),
        label_("HyperTanhGaussianHead '" + name + "'"),
        mean_branch_(store, name + ".mean", input_dim, input_dim, action_dim),
        log_std_branch_(store, name + ".log_std", input_dim, input_dim, action_dim) {}

  Index input_dim() const { return mean_branch_.input_dim(); }
  Index action_dim() const { return mean_branch_.output_dim(); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    mean_branch_.reset_parameters(rng);
    log_std_branch_.reset_parameters(rng);
  }
  void project() {
    mean_branch_.project();
    log_std_branch_.project();
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z,
                                const ConstMatrixRef<Scalar>& noise) {
    require_inputs(z, noise);
    mean_ = mean_branch_.forward(z);
    noise_ = noise;
    SquashedGaussian<Scalar>::forward(mean_, log_std_branch_.forward(z), noise_, kLogStdMin,
                                      kLogStdMax, cache_);
    return cache_.action;
  }

  const Matrix<Scalar>& action() const { return cache_.action; }
  const Matrix<Scalar>& log_prob() const { return cache_.log_prob; }
  const Matrix<Scalar>& mean() const { return mean_; }
  const Matrix<Scalar>& log_std() const { return cache_.log_std; }
  // The log-std branch's raw output r (A x B) of the last forward, before it is bounded into
  // log_std = min + (max - min) (1 + tanh(r)) / 2; mean() is the Gaussian's mean before tanh.
  const Matrix<Scalar>& raw_log_std() const { return log_std_branch_.output(); }
  // The two branches (`<name>.mean.*`, `<name>.log_std.*`).
  HyperHeadBranch<Scalar>& mean_branch() { return mean_branch_; }
  const HyperHeadBranch<Scalar>& mean_branch() const { return mean_branch_; }
  HyperHeadBranch<Scalar>& log_std_branch() { return log_std_branch_; }
  const HyperHeadBranch<Scalar>& log_std_branch() const { return log_std_branch_; }
  // The kept pre-tanh sample x of the last forward.
  const Matrix<Scalar>& pre_tanh() const { return cache_.pre_tanh; }

  // tanh(mean): the evaluation action. No cache.
  Matrix<Scalar> deterministic(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    return mean_branch_.predict(z).array().tanh().matrix();
  }

  // A sample and its log-density, as forward() computes them, without caches.
  Sample sample(const ConstMatrixRef<Scalar>& z, const ConstMatrixRef<Scalar>& noise) const {
    require_inputs(z, noise);
    typename SquashedGaussian<Scalar>::Cache c;
    SquashedGaussian<Scalar>::forward(mean_branch_.predict(z), log_std_branch_.predict(z), noise,
                                      kLogStdMin, kLogStdMax, c);
    return {std::move(c.action), std::move(c.log_prob)};
  }

  // deterministic() and sample() into buffers owned by the head, apart from forward's caches:
  // allocation-free in steady state, not thread-safe. Both return the action (A x B), valid until
  // the next infer_*() call; inferred_log_prob() (1 x B) is infer_sample()'s log-density.
  const Matrix<Scalar>& infer_deterministic(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    inference_.action.resize(action_dim(), z.cols());
    inference_.action = mean_branch_.infer(z).array().tanh().matrix();
    return inference_.action;
  }
  const Matrix<Scalar>& infer_sample(const ConstMatrixRef<Scalar>& z,
                                     const ConstMatrixRef<Scalar>& noise) {
    require_inputs(z, noise);
    SquashedGaussian<Scalar>::forward(mean_branch_.infer(z), log_std_branch_.infer(z), noise,
                                      kLogStdMin, kLogStdMax, inference_);
    return inference_.action;
  }
  const Matrix<Scalar>& inferred_log_prob() const { return inference_.log_prob; }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 const ConstMatrixRef<Scalar>& d_log_prob,
                                 GradMode mode = GradMode::kParamsAndInput) {
    const Index batch = cache_.action.cols();
    require_shape(label_, "action gradient", d_action, action_dim(), batch);
    require_shape(label_, "log-prob gradient", d_log_prob, 1, batch);
    SquashedGaussian<Scalar>::backward(cache_, noise_, d_action, d_log_prob, kLogStdMin, kLogStdMax,
                                       d_mean_, d_raw_);
    input_grad_ = mean_branch_.backward(d_mean_, mode);
    input_grad_ += log_std_branch_.backward(d_raw_, mode);
    return input_grad_;
  }

 private:
  void require_inputs(const ConstMatrixRef<Scalar>& z, const ConstMatrixRef<Scalar>& noise) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    require_shape(label_, "noise", noise, action_dim(), z.cols());
  }

  std::string name_;
  std::string label_;
  HyperHeadBranch<Scalar> mean_branch_, log_std_branch_;
  typename SquashedGaussian<Scalar>::Cache cache_;
  typename SquashedGaussian<Scalar>::Cache inference_;  // infer_*(): kept apart from forward's
  Matrix<Scalar> mean_, noise_, d_mean_, d_raw_, input_grad_;
};

}  // namespace simba
