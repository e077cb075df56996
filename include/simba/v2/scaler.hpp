// SimbaV2's Scaler: a learnable per-feature gain, stored at one scale and applied at another
// (docs/conventions.md#simbav2-layers).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// y = s .* (init / scale) .* x per column, with s a learnable dim x 1 vector stored initialised
// to `scale`: the effective gain starts at `init`, and `scale` only sets the effective learning
// rate of s (a step of d in s moves the gain by d * init / scale).
//   Parameters: `<name>.value` (dim x 1), the stored s. Never projected.
//   forward(X: dim x B) -> Y: dim x B, keeping a copy of X; backward(dY: dim x B) -> dX: dim x B,
//   adding dL/ds unless kInputOnly. Requires a forward() on a batch of the same size first.
// `init` must be finite, `scale` finite and positive. Meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class Scaler {
 public:
  using scalar_type = Scalar;

  Scaler(ParameterStore<Scalar>& store, std::string name, Index dim, double init, double scale)
      : name_(std::move(name)),
        label_("Scaler '" + name_ + "'"),
        dim_(dim),
        init_(init),
        scale_(scale) {
    require(dim > 0, label_, "dimension must be positive");
    require(std::isfinite(init), label_, "init must be finite");
    require(std::isfinite(scale) && scale > 0, label_, "scale must be positive and finite");
    factor_ = static_cast<Scalar>(init / scale);
    value_ = store.parameter(name_ + ".value", dim, 1);
  }
  Scaler(const Scaler&) = delete;
  Scaler& operator=(const Scaler&) = delete;
  Scaler(Scaler&&) noexcept = default;
  Scaler& operator=(Scaler&&) noexcept = default;

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }
  double init() const { return init_; }
  double scale() const { return scale_; }
  // init / scale, rounded to Scalar: the forward's constant factor.
  Scalar factor() const { return factor_; }

  // s = scale everywhere; draws nothing (the engine is taken for the common layer interface).
  void reset_parameters(Rng& /*rng*/) { value().setConstant(static_cast<Scalar>(scale_)); }

  MatrixMap<Scalar> value() { return value_.value(); }
  ConstMatrixMap<Scalar> value() const { return value_.value(); }
  // dL/ds in the store: for composites that fuse the scaling into their own passes.
  MatrixMap<Scalar> value_grad() { return value_.grad(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    input_ = x;
    apply(x, output_);
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, dim_, kAnyDim);
    Matrix<Scalar> y;
    apply(x, y);
    return y;
  }

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layers/layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    apply(x, inference_);
    return inference_;
  }

  // dX = dY .* s * factor; ds += factor * sum over the batch of dY .* X.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, input_.cols());
    const auto gain = value().col(0);
    if (mode == GradMode::kParamsAndInput) {
      auto ds = value_.grad().col(0);
      for (Index j = 0; j < dy.cols(); ++j) ds += factor_ * dy.col(j).cwiseProduct(input_.col(j));
    }
    input_grad_.resize(dim_, dy.cols());
    for (Index j = 0; j < dy.cols(); ++j)
      input_grad_.col(j) = factor_ * dy.col(j).cwiseProduct(gain);
    return input_grad_;
  }

 private:
  // The layer's maths, shared by forward, predict and infer: y = (s * factor) .* x per column.
  void apply(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y) const {
    const auto gain = value().col(0);
    y.resize(dim_, x.cols());
    for (Index j = 0; j < x.cols(); ++j) y.col(j) = factor_ * x.col(j).cwiseProduct(gain);
  }

  std::string name_;
  std::string label_;  // built once: forward/backward must not allocate
  Index dim_;
  double init_, scale_;
  Scalar factor_;
  Parameter<Scalar> value_;
  Matrix<Scalar> input_, output_, input_grad_, inference_;
};

static_assert(is_layer_v<Scaler<float>> && is_layer_v<Scaler<double>>);

}  // namespace simba
