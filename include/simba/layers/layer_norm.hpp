// Layer normalisation over the feature axis (REFERENCE.md section 1).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"

namespace simba {

// Normalises each column (one sample) over its `dim` features with the biased variance, then
// applies a learnable per-feature affine map: y = scale .* (x - mean) / sqrt(var + eps) + bias.
//   Parameters: `<name>.scale` (dim x 1, starts at 1) and `<name>.bias` (dim x 1, starts at 0).
//   forward(X: dim x B) -> Y: dim x B, keeping the normalised activations and 1/std per column.
//   backward(dY: dim x B) -> dX: dim x B (exact, through the statistics); adds dL/dscale and
//   dL/dbias unless mode is kInputOnly. Requires a forward() on a batch of the same size first.
// Each column is processed while it is in cache: statistics, normalisation and output together.
template <typename Scalar>
class LayerNorm {
 public:
  LayerNorm(ParameterStore<Scalar>& store, std::string name, Index dim, double eps = 1e-6)
      : store_(&store),
        name_(std::move(name)),
        label_("LayerNorm '" + name_ + "'"),
        dim_(dim),
        eps_(static_cast<Scalar>(eps)) {
    require(dim > 0, label_, "dimension must be positive");
    require(eps > 0 && std::isfinite(eps), label_, "eps must be positive and finite");
    scale_ = store.declare(name_ + ".scale", dim, 1);
    bias_ = store.declare(name_ + ".bias", dim, 1);
  }

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }

  // Scale 1, bias 0; draws nothing (the engine is taken for the common layer interface).
  void reset_parameters(Rng& /*rng*/) {
    scale().setOnes();
    bias().setZero();
  }

  MatrixMap<Scalar> scale() { return store_->value(scale_); }
  ConstMatrixMap<Scalar> scale() const { return std::as_const(*store_).value(scale_); }
  MatrixMap<Scalar> bias() { return store_->value(bias_); }
  ConstMatrixMap<Scalar> bias() const { return std::as_const(*store_).value(bias_); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    const Index batch = x.cols();
    normalized_.resize(dim_, batch);
    inv_std_.resize(batch);
    output_.resize(dim_, batch);
    const auto gamma = scale().col(0);
    const auto beta = bias().col(0);
    for (Index j = 0; j < batch; ++j) {
      inv_std_(j) = normalize_column(x.col(j), normalized_.col(j));
      output_.col(j) = gamma.cwiseProduct(normalized_.col(j)) + beta;
    }
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, dim_, kAnyDim);
    Matrix<Scalar> y(dim_, x.cols());
    const auto gamma = scale().col(0);
    const auto beta = bias().col(0);
    for (Index j = 0; j < x.cols(); ++j) {
      normalize_column(x.col(j), y.col(j));
      y.col(j) = gamma.cwiseProduct(y.col(j)) + beta;
    }
    return y;
  }

  // With g = dY .* scale and x^ the normalised input, per column:
  //   dX = (g - mean(g) - x^ * mean(g .* x^)) / std.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, normalized_.cols());
    const Index batch = dy.cols();
    input_grad_.resize(dim_, batch);
    const auto gamma = scale().col(0);
    const Scalar inv_dim = Scalar(1) / static_cast<Scalar>(dim_);
    for (Index j = 0; j < batch; ++j) {
      const auto g = dy.col(j).cwiseProduct(gamma);
      const auto xhat = normalized_.col(j);
      const Scalar mean_g = g.sum() * inv_dim;
      const Scalar mean_gx = g.dot(xhat) * inv_dim;
      input_grad_.col(j) = inv_std_(j) * (g.array() - mean_g - mean_gx * xhat.array()).matrix();
    }
    if (mode == GradMode::kParamsAndInput) {
      auto d_scale = store_->grad(scale_).col(0);
      auto d_bias = store_->grad(bias_).col(0);
      for (Index j = 0; j < batch; ++j) {
        d_scale += dy.col(j).cwiseProduct(normalized_.col(j));
        d_bias += dy.col(j);
      }
    }
    return input_grad_;
  }

 private:
  // Writes (x - mean) / sqrt(var + eps) into `out` and returns 1 / sqrt(var + eps). The variance is
  // taken about the mean (two sweeps of a column already in cache), not as E[x^2] - mean^2, which
  // cancels catastrophically in float when |mean| >> std.
  template <typename In, typename Out>
  Scalar normalize_column(const In& x, Out&& out) const {
    const Scalar mean = x.mean();
    const Scalar var = (x.array() - mean).square().mean();
    const Scalar inv_std = Scalar(1) / std::sqrt(var + eps_);
    out = ((x.array() - mean) * inv_std).matrix();
    return inv_std;
  }

  ParameterStore<Scalar>* store_;
  std::string name_;
  std::string label_;
  Index dim_;
  Scalar eps_;
  typename ParameterStore<Scalar>::Id scale_{}, bias_{};
  Matrix<Scalar> normalized_, output_, input_grad_;
  Vector<Scalar> inv_std_;
};

}  // namespace simba
