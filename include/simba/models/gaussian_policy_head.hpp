// A diagonal Gaussian policy head that scores given actions: the log-probability of an action and
// the entropy, with gradients wrt the features and the parameters (PPO's ratio, behaviour cloning),
// in tanh-squashed or unsquashed form.
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/linear.hpp"

namespace simba {

// Whether the policy's action is tanh of the Gaussian variable (in (-1, 1), as SAC's) or the
// Gaussian variable itself (unbounded, as PPO's usual policy).
enum class PolicySquash { kTanh, kNone };

// mean = Linear(Z), log_std = -10 + 6 * (1 + tanh(Linear(Z))) in (-10, 2): the parameters, names
// and initialisation of TanhGaussianHead (`<name>.mean.*`, `<name>.log_std.*`, orthogonal gain 1,
// bias 0), so one head's weights load into the other.
//   forward(Z: input_dim x B, action: A x B) -> log_prob: 1 x B, the log-density of the given
//   actions, keeping what backward needs; entropy() (1 x B) then refers to the same call.
//     kNone: log_prob = sum_i log N(a_i; mean_i, std_i).
//     kTanh: x = atanh(a) with a first clamped to [-(1 - kActionEpsilon), 1 - kActionEpsilon]
//       (an action of exactly +-1, which tanh of a float reaches, gets a finite density), then
//       log_prob = sum_i [log N(x_i; mean_i, std_i) - 2 (log 2 - x_i - softplus(-2 x_i))], the
//       formula of TanhGaussianHead (the second term is log(1 - tanh(x_i)^2)), so both heads give
//       the same log-density to rounding for a = tanh(x) with |x| <= atanh(1 - kActionEpsilon).
//       Actions must be in [-1, 1].
//   entropy = sum_i (log_std_i + 0.5 log(2 pi e)), the Gaussian's. For kTanh this is the entropy
//   of the pre-tanh variable (an upper bound of the squashed action's, which has no closed form;
//   estimate that one as -log_prob of sampled actions).
//   backward(dLogProb: 1 x B, dEntropy: 1 x B) -> dZ: input_dim x B for the loss whose gradients
//   wrt log_prob and entropy are given (either may be zero), adding parameter gradients unless
//   kInputOnly. The actions are data: no gradient flows into them.
//   With u = (x - mean) / std: dlog_prob/dmean = u / std, dlog_prob/dlog_std = u^2 - 1,
//   dentropy/dlog_std = 1, dlog_std/draw = 3 (1 - tanh(raw)^2).
// Shapes and actions are checked at every entry point (std::invalid_argument naming the head).
// Movable, not copyable (its Linear layers view the store).
template <typename Scalar>
class GaussianPolicyHead {
 public:
  using scalar_type = Scalar;

  static constexpr double kLogStdMin = -10.0;
  static constexpr double kLogStdMax = 2.0;
  // How far inside (-1, 1) a squashed action is clamped before atanh: atanh(1 - 1e-6) = 7.25.
  static constexpr double kActionEpsilon = 1e-6;

  GaussianPolicyHead(ParameterStore<Scalar>& store, const std::string& name, Index input_dim,
                     Index action_dim, PolicySquash squash = PolicySquash::kTanh)
      : name_(name),
        label_("GaussianPolicyHead '" + name + "'"),
        squash_(squash),
        mean_layer_(store, name + ".mean", input_dim, action_dim, Init::orthogonal(1.0)),
        log_std_layer_(store, name + ".log_std", input_dim, action_dim, Init::orthogonal(1.0)) {}

  Index input_dim() const { return mean_layer_.input_dim(); }
  Index action_dim() const { return mean_layer_.output_dim(); }
  const std::string& name() const { return name_; }
  PolicySquash squash() const { return squash_; }

  void reset_parameters(Rng& rng) {
    mean_layer_.reset_parameters(rng);
    log_std_layer_.reset_parameters(rng);
  }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z,
                                const ConstMatrixRef<Scalar>& action) {
    require_inputs(z, action);
    score(mean_layer_.forward(z), log_std_layer_.forward(z), action, cache_);
    return cache_.log_prob;
  }

  const Matrix<Scalar>& log_prob() const { return cache_.log_prob; }
  const Matrix<Scalar>& entropy() const { return cache_.entropy; }
  const Matrix<Scalar>& mean() const { return cache_.mean; }
  const Matrix<Scalar>& log_std() const { return cache_.log_std; }

  // log_prob (1 x B) and entropy (1 x B) as forward() computes them, without caches.
  struct Scores {
    Matrix<Scalar> log_prob, entropy;
  };
  Scores predict(const ConstMatrixRef<Scalar>& z, const ConstMatrixRef<Scalar>& action) const {
    require_inputs(z, action);
    Cache c;
    score(mean_layer_.predict(z), log_std_layer_.predict(z), action, c);
    return {std::move(c.log_prob), std::move(c.entropy)};
  }

  // predict's log-probability alone: log pi(action | z), 1 x B.
  Matrix<Scalar> log_prob(const ConstMatrixRef<Scalar>& z,
                          const ConstMatrixRef<Scalar>& action) const {
    return predict(z, action).log_prob;
  }

  // The evaluation action: tanh(mean) (kTanh) or mean (kNone). No cache.
  Matrix<Scalar> deterministic(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    Matrix<Scalar> a = mean_layer_.predict(z);
    if (squash_ == PolicySquash::kTanh) a = a.array().tanh().matrix();
    return a;
  }

  // A sample with caller-given standard normal noise (A x B): x = mean + std .* noise, the action
  // tanh(x) (kTanh) or x (kNone). No cache.
  Matrix<Scalar> sample(const ConstMatrixRef<Scalar>& z,
                        const ConstMatrixRef<Scalar>& noise) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    require_shape(label_, "noise", noise, action_dim(), z.cols());
    const Matrix<Scalar> log_std = bounded_log_std(log_std_layer_.predict(z));
    Matrix<Scalar> x =
        (mean_layer_.predict(z).array() + log_std.array().exp() * noise.array()).matrix();
    if (squash_ == PolicySquash::kTanh) x = x.array().tanh().matrix();
    return x;
  }

  // deterministic() and sample() into buffers owned by the head (apart from forward's caches):
  // bit-identical to them, allocation-free once a batch size has been seen (acting in a loop),
  // not thread-safe. The result is valid until the next infer_*() call.
  const Matrix<Scalar>& infer_deterministic(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    const Matrix<Scalar>& mean = mean_layer_.infer(z);
    inferred_.resize(mean.rows(), mean.cols());
    if (squash_ == PolicySquash::kTanh)
      inferred_.array() = mean.array().tanh();
    else
      inferred_ = mean;
    return inferred_;
  }
  const Matrix<Scalar>& infer_sample(const ConstMatrixRef<Scalar>& z,
                                     const ConstMatrixRef<Scalar>& noise) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    require_shape(label_, "noise", noise, action_dim(), z.cols());
    const Matrix<Scalar>& mean = mean_layer_.infer(z);
    const Matrix<Scalar>& raw = log_std_layer_.infer(z);
    const Scalar half_range = Scalar(0.5 * (kLogStdMax - kLogStdMin));
    inferred_log_std_.resize(raw.rows(), raw.cols());
    inferred_log_std_.array() = Scalar(kLogStdMin) + half_range * (Scalar(1) + raw.array().tanh());
    inferred_.resize(mean.rows(), mean.cols());
    inferred_.array() = mean.array() + inferred_log_std_.array().exp() * noise.array();
    if (squash_ == PolicySquash::kTanh) inferred_.array() = inferred_.array().tanh();
    return inferred_;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_log_prob,
                                 const ConstMatrixRef<Scalar>& d_entropy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    const Index batch = cache_.log_prob.cols();
    require_shape(label_, "log-prob gradient", d_log_prob, 1, batch);
    require_shape(label_, "entropy gradient", d_entropy, 1, batch);
    const Index rows = action_dim();
    d_mean_.resize(rows, batch);
    d_raw_.resize(rows, batch);
    const Scalar half_range = Scalar(0.5 * (kLogStdMax - kLogStdMin));
    for (Index j = 0; j < batch; ++j) {
      const Scalar dl = d_log_prob(0, j), dh = d_entropy(0, j);
      const auto u = cache_.u.col(j).array();
      d_mean_.col(j).array() = dl * u / cache_.std.col(j).array();
      d_raw_.col(j).array() = (dl * (u.square() - Scalar(1)) + dh) * half_range *
                              (Scalar(1) - cache_.tanh_raw.col(j).array().square());
    }
    input_grad_ = mean_layer_.backward(d_mean_, mode);
    input_grad_ += log_std_layer_.backward(d_raw_, mode);
    return input_grad_;
  }

 private:
  struct Cache {
    Matrix<Scalar> mean, tanh_raw, log_std, std, u, log_prob, entropy;
  };

  static Matrix<Scalar> bounded_log_std(const Matrix<Scalar>& raw) {
    const Scalar half_range = Scalar(0.5 * (kLogStdMax - kLogStdMin));
    return (Scalar(kLogStdMin) + half_range * (Scalar(1) + raw.array().tanh())).matrix();
  }

  void require_inputs(const ConstMatrixRef<Scalar>& z, const ConstMatrixRef<Scalar>& action) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    require_shape(label_, "action", action, action_dim(), z.cols());
    if (squash_ == PolicySquash::kTanh)
      require((action.array().abs() <= Scalar(1)).all(), label_.c_str(),
              "squashed actions must be in [-1, 1] (and not NaN)");
    else
      require(action.allFinite(), label_.c_str(), "actions must be finite");
  }

  // The head's maths, shared by forward and predict.
  void score(const Matrix<Scalar>& mean, const Matrix<Scalar>& raw,
             const ConstMatrixRef<Scalar>& action, Cache& c) const {
    const Scalar half_range = Scalar(0.5 * (kLogStdMax - kLogStdMin));
    const Scalar half_log_2pi = Scalar(0.5 * std::log(2.0 * 3.14159265358979323846));
    const Scalar log_2 = Scalar(std::log(2.0));
    const Scalar bound = Scalar(1.0 - kActionEpsilon);
    const Index rows = action.rows(), batch = action.cols();
    c.mean = mean;
    c.tanh_raw.resize(rows, batch);
    c.tanh_raw.array() = raw.array().tanh();
    c.log_std.resize(rows, batch);
    c.log_std.array() = Scalar(kLogStdMin) + half_range * (Scalar(1) + c.tanh_raw.array());
    c.std.resize(rows, batch);
    c.std.array() = c.log_std.array().exp();
    c.u.resize(rows, batch);
    c.log_prob.resize(1, batch);
    if (squash_ == PolicySquash::kTanh) {
      // c.u holds x = atanh(clamped action) first, then (x - mean) / std.
      c.u.array() = action.array().max(-bound).min(bound).atanh();
      for (Index j = 0; j < batch; ++j) {
        const auto x = c.u.col(j).array();
        c.log_prob(0, j) =
            -(Scalar(2) *
              (log_2 - x -
               ((Scalar(-2) * x).max(Scalar(0)) + (Scalar(-2) * x.abs()).exp().log1p())))
                 .sum();
      }
      c.u.array() = (c.u.array() - mean.array()) / c.std.array();
    } else {
      c.u.array() = (action.array() - mean.array()) / c.std.array();
      c.log_prob.setZero();
    }
    c.log_prob += (Scalar(-0.5) * c.u.array().square() - c.log_std.array() - half_log_2pi)
                      .matrix()
                      .colwise()
                      .sum();
    c.entropy.resize(1, batch);
    c.entropy = c.log_std.colwise().sum();
    c.entropy.array() += static_cast<Scalar>(rows) * (Scalar(0.5) + half_log_2pi);
  }

  std::string name_;
  std::string label_;
  PolicySquash squash_;
  Linear<Scalar> mean_layer_, log_std_layer_;
  Cache cache_;
  Matrix<Scalar> d_mean_, d_raw_, input_grad_;
  Matrix<Scalar> inferred_, inferred_log_std_;  // infer_*(), kept apart from forward's cache
};

}  // namespace simba
