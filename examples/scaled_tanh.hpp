// A user-defined layer: y = scale .* tanh(x), with a learnable per-feature scale (starts at 1).
// It meets simba's layer shape (include/simba/layers/layer.hpp), so a Sequential takes it by name
// like the library's own layers. Used by examples/custom_layer.cpp and tests/nn/layer_test.cpp.
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace example {

using simba::ConstMatrixRef;
using simba::GradMode;
using simba::Index;
using simba::Matrix;

//   Parameters: `<name>.scale` (dim x 1).
//   forward(X: dim x B) -> Y: dim x B, keeping tanh(X) for backward.
//   backward(dY) -> dX = dY .* scale .* (1 - tanh(X)^2); adds dscale = sum_j dY .* tanh(X).
template <typename Scalar>
class ScaledTanh {
 public:
  using scalar_type = Scalar;

  ScaledTanh(simba::ParameterStore<Scalar>& store, std::string name, Index dim)
      : name_(std::move(name)), label_("ScaledTanh '" + name_ + "'"), dim_(dim) {
    simba::require(dim > 0, label_, "dimension must be positive");
    scale_ = store.parameter(name_ + ".scale", dim, 1);
  }

  const std::string& name() const { return name_; }
  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  void reset_parameters(simba::Rng& /*rng*/) { scale_.value().setOnes(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    simba::require_shape(label_, "input", x, dim_, simba::kAnyDim);
    tanh_ = x.array().tanh().matrix();
    apply(tanh_, output_);
    return output_;
  }

  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    simba::require_shape(label_, "input", x, dim_, simba::kAnyDim);
    Matrix<Scalar> y = x.array().tanh().matrix();
    apply(y, y);
    return y;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    simba::require_shape(label_, "output gradient", dy, dim_, tanh_.cols());
    if (mode == GradMode::kParamsAndInput)
      scale_.grad().col(0) += (dy.array() * tanh_.array()).matrix().rowwise().sum();
    input_grad_ = ((dy.array() * (Scalar(1) - tanh_.array().square())).colwise() *
                   scale_.value().col(0).array())
                      .matrix();
    return input_grad_;
  }

 private:
  // The maths, once: y = scale .* t (column by column), for t = tanh(x).
  void apply(const Matrix<Scalar>& t, Matrix<Scalar>& y) const {
    y = (t.array().colwise() * scale_.value().col(0).array()).matrix();
  }

  std::string name_, label_;
  Index dim_;
  simba::Parameter<Scalar> scale_;
  Matrix<Scalar> tanh_, output_, input_grad_;
};

static_assert(simba::is_layer_v<ScaledTanh<float>> && simba::is_layer_v<ScaledTanh<double>>);

}  // namespace example
