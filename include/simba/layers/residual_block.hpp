// SimBa's residual feed-forward block (docs/conventions.md#simba-network).
#pragma once

#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parallel.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"
#include "simba/layers/sequential.hpp"

namespace simba {

// Pre-LayerNorm inverted bottleneck with a linear skip path:
//   y = x + fc2(relu(fc1(ln(x)))),  fc1: dim -> expansion*dim, fc2: expansion*dim -> dim.
//   No activation after the add. The paper's ablations drop the LayerNorm (pre_layer_norm = false:
//   y = x + fc2(relu(fc1(x)))) or the skip path (residual = false: y = fc2(relu(fc1(ln(x))))).
//   Parameters: `<name>.ln.scale/bias` (only with pre_layer_norm), `<name>.fc1.weight/bias`,
//   `<name>.fc2.weight/bias`; fc1 and fc2 start truncated He-normal, biases 0.
//   forward(X: dim x B) -> Y: dim x B; backward(dY: dim x B) -> dX: dim x B, adding parameter
//   gradients unless kInputOnly. Requires a forward() on a batch of the same size first.
// The branch is a Sequential listed once in the constructor; the block adds the skip path. Meets
// the layer shape (layers/layer.hpp). expansion * dim must be at most kMaxParameters (checked
// before the product is formed).
template <typename Scalar>
class ResidualBlock {
 public:
  using scalar_type = Scalar;

  ResidualBlock(ParameterStore<Scalar>& store, std::string name, Index dim, Index expansion = 4,
                bool pre_layer_norm = true, bool residual = true)
      : name_(std::move(name)),
        label_("ResidualBlock '" + name_ + "'"),
        dim_(checked_dim(label_, dim, expansion)),
        hidden_(checked_size_product(dim, expansion, label_, "hidden width dim * expansion")),
        pre_layer_norm_(pre_layer_norm),
        residual_(residual),
        branch_(store, name_) {
    if (pre_layer_norm) branch_.template add<LayerNorm<Scalar>>("ln", dim_);
    branch_.template add<Linear<Scalar>>("fc1", dim_, hidden_, Init::truncated_he_normal());
    branch_.template add<ReLU<Scalar>>("relu", hidden_);
    branch_.template add<Linear<Scalar>>("fc2", hidden_, dim_, Init::truncated_he_normal());
  }

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  Index hidden_dim() const { return hidden_; }
  bool pre_layer_norm() const { return pre_layer_norm_; }
  bool residual() const { return residual_; }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) { branch_.reset_parameters(rng); }

  // Returns a buffer owned by the block (or, without the skip path, by fc2).
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x);

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const;

  // predict's result in a buffer owned by the layer, apart from forward's caches: resized only
  // when the batch changes, so steady-state acting allocates nothing. Valid until the next infer();
  // not safe to call from several threads (layer.hpp).
  const Matrix<Scalar>& infer(const ConstMatrixRef<Scalar>& x);

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput);

 private:
  static Index checked_dim(const std::string& label, Index dim, Index expansion) {
    require(dim > 0, label, "dimension must be positive");
    require(expansion > 0, label, "expansion must be positive");
    return dim;
  }

  std::string name_;
  std::string label_;
  Index dim_;
  Index hidden_;
  bool pre_layer_norm_;
  bool residual_;
  Index batch_ = 0;            // batch size of the last forward
  Sequential<Scalar> branch_;  // [ln], fc1, relu, fc2
  Matrix<Scalar> output_, input_grad_, inference_;
};

template <typename Scalar>
const Matrix<Scalar>& ResidualBlock<Scalar>::forward(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  const Matrix<Scalar>& branch = branch_.forward(x);
  batch_ = x.cols();
  if (!residual_) return branch;
  // In column blocks on Eigen's threads (core/parallel.hpp): elementwise, so the same values.
  output_.resize(dim_, x.cols());
  for_column_blocks(x.cols(), dim_, [&](Index begin, Index count) {
    output_.middleCols(begin, count) = x.middleCols(begin, count) + branch.middleCols(begin, count);
  });
  return output_;
}

template <typename Scalar>
Matrix<Scalar> ResidualBlock<Scalar>::predict(const ConstMatrixRef<Scalar>& x) const {
  require_shape(label_, "input", x, dim_, kAnyDim);
  Matrix<Scalar> y = branch_.predict(x);
  if (residual_) y += x;
  return y;
}

template <typename Scalar>
const Matrix<Scalar>& ResidualBlock<Scalar>::infer(const ConstMatrixRef<Scalar>& x) {
  require_shape(label_, "input", x, dim_, kAnyDim);
  const Matrix<Scalar>& branch = branch_.infer(x);
  if (!residual_) return branch;
  inference_.resize(dim_, x.cols());
  inference_ = branch + x;  // predict's order: y = branch, then y += x
  return inference_;
}

template <typename Scalar>
const Matrix<Scalar>& ResidualBlock<Scalar>::backward(const ConstMatrixRef<Scalar>& dy,
                                                      GradMode mode) {
  require_shape(label_, "output gradient", dy, dim_, batch_);
  const Matrix<Scalar>& d_branch = branch_.backward(dy, mode);
  if (!residual_) return d_branch;
  // As in forward.
  input_grad_.resize(dim_, dy.cols());
  for_column_blocks(dy.cols(), dim_, [&](Index begin, Index count) {
    input_grad_.middleCols(begin, count) =
        dy.middleCols(begin, count) + d_branch.middleCols(begin, count);
  });
  return input_grad_;
}

#ifdef SIMBA_COMPILED_LIBRARY
// Built once into simba::compiled (src/instantiate.hpp); see core/gemm.hpp.
extern template class ResidualBlock<float>;
extern template class ResidualBlock<double>;
#endif

static_assert(is_layer_v<ResidualBlock<float>> && is_layer_v<ResidualBlock<double>>);

}  // namespace simba
