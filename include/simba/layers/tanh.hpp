// Hyperbolic tangent, elementwise tanh(x): a bounded output layer (deterministic policies) or
// hidden activation.
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// No parameters; meets the layer shape (layers/layer.hpp). forward(X: d x B) -> tanh(X), keeping
// the output for backward. backward(dY: d x B) -> dY .* (1 - tanh(X)^2). Holds no view of a store,
// so copying it cannot alias.
template <typename Scalar>
class Tanh {
 public:
  using scalar_type = Scalar;

  Tanh(std::string name, Index dim)
      : dim_(dim), name_(std::move(name)), label_("Tanh '" + name_ + "'") {
    require(dim > 0, label_, "dimension must be positive");
  }
  // The layer shape's constructor; declares nothing.
  Tanh(ParameterStore<Scalar>& /*store*/, std::string name, Index dim)
      : Tanh(std::move(name), dim) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }

  // No parameters: draws nothing.
  void reset_parameters(Rng& /*rng*/) {}

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    squash(x, output_);
    return output_;
  }

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, dim_, kAnyDim);
    Matrix<Scalar> y;
    squash(x, y);
    return y;
  }

  // predict's result in a buffer owned by the layer, apart from forward's caches (layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    squash(x, inference_);
    return inference_;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode /*mode*/ = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, output_.cols());
    input_grad_.resize(dim_, dy.cols());
    input_grad_.array() = dy.array() * (Scalar(1) - output_.array().square());
    return input_grad_;
  }

 private:
  static void squash(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) {
    y.resize(x.rows(), x.cols());
    y.array() = x.array().tanh();
  }

  Index dim_;
  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Matrix<Scalar> output_, input_grad_, inference_;
};

static_assert(is_layer_v<Tanh<float>> && is_layer_v<Tanh<double>>);

}  // namespace simba
