// The deterministic policy's output layer (DDPG, TD3): action = tanh(Linear(Z)).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/layers/linear.hpp"

namespace simba {

// action = tanh(W Z + b) in (-1, 1)^A, orthogonal init with gain 1 (like every SimBa head), bias 0.
//   Parameters: `<name>.weight` (A x input_dim), `<name>.bias` (A x 1).
//   forward(Z: input_dim x B) -> action: A x B, keeping the action for backward.
//   backward(dAction: A x B) -> dZ: input_dim x B, with dpre = dAction .* (1 - action^2); adds
//   parameter gradients unless kInputOnly. Requires a forward() on a batch of the same size first.
// Meets the layer shape (layers/layer.hpp). Movable, not copyable (its Linear views the store).
template <typename Scalar>
class DeterministicTanhHead {
 public:
  using scalar_type = Scalar;

  DeterministicTanhHead(ParameterStore<Scalar>& store, std::string name, Index input_dim,
                        Index action_dim)
      : label_("DeterministicTanhHead '" + name + "'"),
        linear_(store, std::move(name), input_dim, action_dim, Init::orthogonal(1.0)) {}

  Index input_dim() const { return linear_.input_dim(); }
  Index output_dim() const { return linear_.output_dim(); }
  Index action_dim() const { return linear_.output_dim(); }
  const std::string& name() const { return linear_.name(); }

  void reset_parameters(Rng& rng) { linear_.reset_parameters(rng); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    squash(linear_.forward(z), action_);
    return action_;
  }

  // forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& z) const {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    Matrix<Scalar> a;
    squash(linear_.predict(z), a);
    return a;
  }

  // predict into a buffer owned by the head (apart from forward's caches): bit-identical,
  // allocation-free in steady state, not thread-safe; valid until the next infer().
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& z) {
    require_shape(label_, "input", z, input_dim(), kAnyDim);
    squash(linear_.infer(z), inference_);
    return inference_;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& d_action,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "action gradient", d_action, action_dim(), action_.cols());
    d_pre_.resize(action_dim(), action_.cols());
    d_pre_.array() = d_action.array() * (Scalar(1) - action_.array().square());
    return linear_.backward(d_pre_, mode);
  }

 private:
  // The head's maths, shared by forward, predict and infer.
  static void squash(const Matrix<Scalar>& pre, Matrix<Scalar>& a) {
    a.resize(pre.rows(), pre.cols());
    a.array() = pre.array().tanh();
  }

  std::string label_;
  Linear<Scalar> linear_;
  Matrix<Scalar> action_, inference_, d_pre_;
};

static_assert(is_layer_v<DeterministicTanhHead<float>> &&
              is_layer_v<DeterministicTanhHead<double>>);

}  // namespace simba
