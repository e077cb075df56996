// Layer normalisation over the feature axis (docs/conventions.md#simba-network).
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/parallel.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"

namespace simba {

// Normalises each column (one sample) over its `dim` features with the biased variance, then
// applies a learnable per-feature affine map: y = scale .* (x - mean) / sqrt(var + eps) + bias.
//   Parameters: `<name>.scale` (dim x 1, starts at 1) and `<name>.bias` (dim x 1, starts at 0).
//   forward(X: dim x B) -> Y: dim x B, keeping the normalised activations and 1/std per column.
//   backward(dY: dim x B) -> dX: dim x B (exact, through the statistics); adds dL/dscale and
//   dL/dbias unless mode is kInputOnly. Requires a forward() on a batch of the same size first.
// Each column is processed while it is in cache: statistics, normalisation and output together.
// Meets the layer shape (layers/layer.hpp).
template <typename Scalar>
class LayerNorm {
 public:
  using scalar_type = Scalar;

  LayerNorm(ParameterStore<Scalar>& store, std::string name, Index dim, double eps = 1e-6)
      : name_(std::move(name)),
        label_("LayerNorm '" + name_ + "'"),
        dim_(dim),
        eps_(static_cast<Scalar>(eps)) {
    require(dim > 0, label_, "dimension must be positive");
    require(eps > 0 && std::isfinite(eps), label_, "eps must be positive and finite");
    scale_ = store.parameter(name_ + ".scale", dim, 1);
    bias_ = store.parameter(name_ + ".bias", dim, 1);
  }
  LayerNorm(const LayerNorm&) = delete;
  LayerNorm& operator=(const LayerNorm&) = delete;
  LayerNorm(LayerNorm&&) noexcept = default;
  LayerNorm& operator=(LayerNorm&&) noexcept = default;

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  const std::string& name() const { return name_; }

  // Scale 1, bias 0; draws nothing (the engine is taken for the common layer interface).
  void reset_parameters(Rng& /*rng*/);

  MatrixMap<Scalar> scale() { return scale_.value(); }
  ConstMatrixMap<Scalar> scale() const { return scale_.value(); }
  MatrixMap<Scalar> bias() { return bias_.value(); }
  ConstMatrixMap<Scalar> bias() const { return bias_.value(); }

  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x);

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const;

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x);

  // With g = dY .* scale and x^ the normalised input, per column:
  //   dX = (g - mean(g) - x^ * mean(g .* x^)) / std.
  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput);

 private:
  // The layer's maths, shared by forward and predict: y = scale .* x^ + bias per column, with the
  // normalised x^ kept in `xhat` and 1/std in `inv_std` when given (both sized by the caller), and
  // written into y itself otherwise.
  void apply(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y, Matrix<Scalar>* xhat,
             Vector<Scalar>* inv_std) const;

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

  std::string name_;
  std::string label_;
  Index dim_;
  Scalar eps_;
  Parameter<Scalar> scale_, bias_;
  Matrix<Scalar> normalized_, output_, input_grad_, inference_;
  Vector<Scalar> inv_std_;
};

template <typename Scalar>
void LayerNorm<Scalar>::reset_parameters(Rng& /*rng*/) {
  scale().setOnes();
  bias().setZero();
}

template <typename Scalar>
const Matrix<Scalar>& LayerNorm<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  normalized_.resize(dim_, x.cols());
  inv_std_.resize(x.cols());
  apply(x, output_, &normalized_, &inv_std_);
  return output_;
}

template <typename Scalar>
Matrix<Scalar> LayerNorm<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, dim_, kAnyDim);
  Matrix<Scalar> y;
  apply(x, y, nullptr, nullptr);
  return y;
}

template <typename Scalar>
const Matrix<Scalar>& LayerNorm<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  apply(x, inference_, nullptr, nullptr);
  return inference_;
}

template <typename Scalar>
const Matrix<Scalar>& LayerNorm<Scalar>::backward(const ConstMatrixRef<Scalar>& dy, GradMode mode) {
  require_shape(label_, "output gradient", dy, dim_, normalized_.cols());
  const Index batch = dy.cols();
  input_grad_.resize(dim_, batch);
  const auto gamma = scale().col(0);
  const Scalar inv_dim = Scalar(1) / static_cast<Scalar>(dim_);
  // In column blocks on Eigen's threads (core/parallel.hpp): per-column maths, the same values.
  for_column_blocks(batch, dim_, [&](Index begin, Index count) {
    for (Index j = begin; j < begin + count; ++j) {
      const auto g = dy.col(j).cwiseProduct(gamma);
      const auto xhat = normalized_.col(j);
      const Scalar mean_g = g.sum() * inv_dim;
      const Scalar mean_gx = g.dot(xhat) * inv_dim;
      input_grad_.col(j) = inv_std_(j) * (g.array() - mean_g - mean_gx * xhat.array()).matrix();
    }
  });
  // Sums over the batch, in its order: serial, so that they do not depend on the thread count.
  if (mode == GradMode::kParamsAndInput) {
    auto d_scale = scale_.grad().col(0);
    auto d_bias = bias_.grad().col(0);
    for (Index j = 0; j < batch; ++j) {
      d_scale += dy.col(j).cwiseProduct(normalized_.col(j));
      d_bias += dy.col(j);
    }
  }
  return input_grad_;
}

template <typename Scalar>
void LayerNorm<Scalar>::apply(const ConstMatrixRef<Scalar>& x, Matrix<Scalar>& y,
                              Matrix<Scalar>* xhat, Vector<Scalar>* inv_std) const {
  y.resize(dim_, x.cols());
  Matrix<Scalar>& normalized = xhat ? *xhat : y;
  const auto gamma = scale().col(0);
  const auto beta = bias().col(0);
  // In column blocks on Eigen's threads (core/parallel.hpp): per-column maths, the same values.
  for_column_blocks(x.cols(), dim_, [&](Index begin, Index count) {
    for (Index j = begin; j < begin + count; ++j) {
      const Scalar s = normalize_column(x.col(j), normalized.col(j));
      if (inv_std) (*inv_std)(j) = s;
      y.col(j) = gamma.cwiseProduct(normalized.col(j)) + beta;
    }
  });
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class LayerNorm<float>;
extern template class LayerNorm<double>;
#endif

static_assert(is_layer_v<LayerNorm<float>> && is_layer_v<LayerNorm<double>>);

}  // namespace simba
