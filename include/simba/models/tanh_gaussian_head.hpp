// The actor's output layer: a tanh-squashed diagonal Gaussian policy
// (docs/conventions.md#actor-and-critic-heads).
#pragma once

#include <cmath>
#include <string>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/linear.hpp"
#include "simba/models/squashed_gaussian.hpp"

namespace simba {

// mean = Linear(Z), log_std = -10 + 6 * (1 + tanh(Linear(Z))) in (-10, 2), and with caller-given
// standard normal noise (reparameterised): x = mean + std .* noise, action = tanh(x),
//   log_prob = sum_i [log N(x_i; mean_i, std_i) - 2 * (log 2 - x_i - softplus(-2 x_i))],
// the second term being log(1 - tanh(x_i)^2) written so it neither overflows nor cancels.
//   Parameters: `<name>.mean.*` and `<name>.log_std.*`, both input_dim -> A, orthogonal gain 1.
//   forward(Z: input_dim x B, noise: A x B) -> action: A x B, caching what backward needs;
//   log_prob(), mean(), log_std() then refer to that forward.
//   backward(dAction: A x B, dLogProb: 1 x B) -> dZ: input_dim x B for the loss whose gradients
//   with respect to the action and the log-density are given (either may be zero), adding
//   parameter gradients unless kInputOnly.
// Constructed like a layer (store, name, sizes); not a layer itself, since forward takes the noise
// and backward two upstream gradients. Movable, not copyable (its Linear layers view the store).
template <typename Scalar>
class TanhGaussianHead {
 public:
  using scalar_type = Scalar;

  static constexpr double kLogStdMin = -10.0;
  static constexpr double kLogStdMax = 2.0;

  TanhGaussianHead(ParameterStore<Scalar>& store, const std::string& name, Index input_dim,
                   Index action_dim)
      : name_(name),
        label_("TanhGaussianHead '" + name + "'"),
        mean_layer_(store, name + ".mean", input_dim, action_dim, Init::orthogonal(1.0)),
        log_std_layer_(store, name + ".log_std", input_dim, action_dim, Init::orthogonal(1.0)) {}

  Index input_dim() const { return mean_layer_.input_dim(); }
  Index action_dim() const { return mean_layer_.output_dim(); }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng);

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z,
                                const ConstMatrixRef<Scalar>& noise);

  const Matrix<Scalar>& action() const { return cache_.action; }
  const Matrix<Scalar>& log_prob() const { return cache_.log_prob; }
  const Matrix<Scalar>& mean() const { return mean_; }
  const Matrix<Scalar>& log_std() const { return cache_.log_std; }
  // The log-std layer's raw output r (A x B) of the last forward, before it is bounded into
  // log_std = -10 + 6 (1 + tanh(r)); mean() is the Gaussian's mean before tanh.
  const Matrix<Scalar>& raw_log_std() const { return raw_log_std_; }

  // tanh(mean): the evaluation action. No cache.
  Matrix<Scalar> deterministic(const ConstMatrixRef<Scalar>& z) const;

  // A sample and its log-density, as forward() computes them, without caches.
  TanhGaussianSample<Scalar> sample(const ConstMatrixRef<Scalar>& z,
                                    const ConstMatrixRef<Scalar>& noise) const;

  // deterministic() and sample() into buffers owned by the head, apart from forward's caches:
  // allocation-free in steady state, not thread-safe. Both return the action (A x B), valid until
  // the next infer_*() call; inferred_log_prob() (1 x B) is infer_sample()'s log-density.
  const Matrix<Scalar>& infer_deterministic(const ConstMatrixRef<Scalar>& z);
  const Matrix<Scalar>& infer_sample(const ConstMatrixRef<Scalar>& z,
                                     const ConstMatrixRef<Scalar>& noise);
  const Matrix<Scalar>& inferred_log_prob() const { return inference_.log_prob; }

  // With a = tanh(x): d log_prob / dx_i = 2 a_i (the derivative of -log(1 - a_i^2)), dx/dmean = 1,
  // dx/dlog_std = std .* noise, and d log_prob / dlog_std_i has the extra -1 of -log std_i (the
  // Gaussian term's (x - mean) / std is the noise, a constant).
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 const ConstMatrixRef<Scalar>& d_log_prob,
                                 GradMode mode = GradMode::kParamsAndInput);

 private:
  using Cache = typename SquashedGaussian<Scalar>::Cache;

  void require_inputs(const ConstMatrixRef<Scalar>& z, const ConstMatrixRef<Scalar>& noise) const;

  static void squash(const ConstMatrixRef<Scalar>& mean, const ConstMatrixRef<Scalar>& raw,
                     const ConstMatrixRef<Scalar>& noise, Cache& c);

  std::string name_;
  std::string label_;
  Linear<Scalar> mean_layer_, log_std_layer_;
  Cache cache_;
  Cache inference_;  // infer_*(): the same quantities, kept apart from forward's
  Matrix<Scalar> mean_, raw_log_std_, noise_, d_mean_, d_raw_, input_grad_;
};

template <typename Scalar>
void TanhGaussianHead<Scalar>::reset_parameters(Rng& rng) {
  mean_layer_.reset_parameters(rng);
  log_std_layer_.reset_parameters(rng);
}

template <typename Scalar>
const Matrix<Scalar>& TanhGaussianHead<Scalar>::forward(const ConstMatrixRef<Scalar>& z,
                                                        const ConstMatrixRef<Scalar>& noise) {
  require_inputs(z, noise);
  mean_ = mean_layer_.forward(z);
  noise_ = noise;
  raw_log_std_ = log_std_layer_.forward(z);
  squash(mean_, raw_log_std_, noise_, cache_);
  return cache_.action;
}

template <typename Scalar>
Matrix<Scalar> TanhGaussianHead<Scalar>::deterministic(const ConstMatrixRef<Scalar>& z) const {
  require_shape(label_, "input", z, input_dim(), kAnyDim);
  return mean_layer_.predict(z).array().tanh().matrix();
}

template <typename Scalar>
TanhGaussianSample<Scalar> TanhGaussianHead<Scalar>::sample(
    const ConstMatrixRef<Scalar>& z, const ConstMatrixRef<Scalar>& noise) const {
  require_inputs(z, noise);
  Cache c;
  squash(mean_layer_.predict(z), log_std_layer_.predict(z), noise, c);
  return {std::move(c.action), std::move(c.log_prob)};
}

template <typename Scalar>
const Matrix<Scalar>& TanhGaussianHead<Scalar>::infer_deterministic(
    const ConstMatrixRef<Scalar>& z) {
  require_shape(label_, "input", z, input_dim(), kAnyDim);
  inference_.action.resize(action_dim(), z.cols());
  inference_.action = mean_layer_.infer(z).array().tanh().matrix();
  return inference_.action;
}

template <typename Scalar>
const Matrix<Scalar>& TanhGaussianHead<Scalar>::infer_sample(const ConstMatrixRef<Scalar>& z,
                                                             const ConstMatrixRef<Scalar>& noise) {
  require_inputs(z, noise);
  squash(mean_layer_.infer(z), log_std_layer_.infer(z), noise, inference_);
  return inference_.action;
}

template <typename Scalar>
const Matrix<Scalar>& TanhGaussianHead<Scalar>::backward(const ConstMatrixRef<Scalar>& d_action,
                                                         const ConstMatrixRef<Scalar>& d_log_prob,
                                                         GradMode mode) {
  const Index batch = cache_.action.cols();
  require_shape(label_, "action gradient", d_action, action_dim(), batch);
  require_shape(label_, "log-prob gradient", d_log_prob, 1, batch);
  SquashedGaussian<Scalar>::backward(cache_, noise_, d_action, d_log_prob, kLogStdMin, kLogStdMax,
                                     d_mean_, d_raw_);
  input_grad_ = mean_layer_.backward(d_mean_, mode);
  input_grad_ += log_std_layer_.backward(d_raw_, mode);
  return input_grad_;
}

template <typename Scalar>
void TanhGaussianHead<Scalar>::require_inputs(const ConstMatrixRef<Scalar>& z,
                                              const ConstMatrixRef<Scalar>& noise) const {
  require_shape(label_, "input", z, input_dim(), kAnyDim);
  require_shape(label_, "noise", noise, action_dim(), z.cols());
}

template <typename Scalar>
void TanhGaussianHead<Scalar>::squash(const ConstMatrixRef<Scalar>& mean,
                                      const ConstMatrixRef<Scalar>& raw,
                                      const ConstMatrixRef<Scalar>& noise, Cache& c) {
  SquashedGaussian<Scalar>::forward(mean, raw, noise, kLogStdMin, kLogStdMax, c);
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class TanhGaussianHead<float>;
extern template class TanhGaussianHead<double>;
#endif

}  // namespace simba
