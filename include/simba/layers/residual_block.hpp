// SimBa's residual feed-forward block (REFERENCE.md section 1).
#pragma once

#include <optional>
#include <string>
#include <utility>

#include "simba/core/error.hpp"
#include "simba/core/init.hpp"
#include "simba/core/parameter_store.hpp"
#include "simba/core/random.hpp"
#include "simba/core/types.hpp"
#include "simba/layers/layer_norm.hpp"
#include "simba/layers/linear.hpp"
#include "simba/layers/relu.hpp"

namespace simba {

// Pre-LayerNorm inverted bottleneck with a linear skip path:
//   y = x + fc2(relu(fc1(ln(x)))),  fc1: dim -> expansion*dim, fc2: expansion*dim -> dim.
//   No activation after the add. The paper's ablations drop the LayerNorm (pre_layer_norm = false:
//   y = x + fc2(relu(fc1(x)))) or the skip path (residual = false: y = fc2(relu(fc1(ln(x))))).
//   Parameters: `<name>.ln.scale/bias` (only with pre_layer_norm), `<name>.fc1.weight/bias`,
//   `<name>.fc2.weight/bias`; fc1 and fc2 start truncated He-normal, biases 0.
//   forward(X: dim x B) -> Y: dim x B; backward(dY: dim x B) -> dX: dim x B, adding parameter
//   gradients unless kInputOnly. Requires a forward() on a batch of the same size first.
template <typename Scalar>
class ResidualBlock {
 public:
  ResidualBlock(ParameterStore<Scalar>& store, const std::string& name, Index dim,
                Index expansion = 4, bool pre_layer_norm = true, bool residual = true)
      : name_(name),
        label_("ResidualBlock '" + name + "'"),
        dim_(checked_dim(label_, dim, expansion)),
        hidden_(dim * expansion),
        residual_(residual),
        ln_(pre_layer_norm
                ? std::optional<LayerNorm<Scalar>>(std::in_place, store, name + ".ln", dim)
                : std::nullopt),
        fc1_(store, name + ".fc1", dim, hidden_, Init::truncated_he_normal()),
        relu_(hidden_, name + ".relu"),
        fc2_(store, name + ".fc2", hidden_, dim, Init::truncated_he_normal()) {}

  Index input_dim() const { return dim_; }
  Index output_dim() const { return dim_; }
  Index hidden_dim() const { return hidden_; }
  bool pre_layer_norm() const { return ln_.has_value(); }
  bool residual() const { return residual_; }
  const std::string& name() const { return name_; }

  void reset_parameters(Rng& rng) {
    if (ln_) ln_->reset_parameters(rng);
    fc1_.reset_parameters(rng);
    fc2_.reset_parameters(rng);
  }

  // Returns a buffer owned by the block (or, without the skip path, by fc2).
  const Matrix<Scalar>& forward(const ConstMatrixRef<Scalar>& x) {
    require_shape(label_, "input", x, dim_, kAnyDim);
    const Matrix<Scalar>& pre = ln_ ? fc1_.forward(ln_->forward(x)) : fc1_.forward(x);
    const Matrix<Scalar>& branch = fc2_.forward(relu_.forward(pre));
    batch_ = x.cols();
    if (!residual_) return branch;
    output_ = x + branch;
    return output_;
  }

  // Forward without caches; safe to call from several threads.
  Matrix<Scalar> predict(const ConstMatrixRef<Scalar>& x) const {
    require_shape(label_, "input", x, dim_, kAnyDim);
    const Matrix<Scalar> pre = ln_ ? fc1_.predict(ln_->predict(x)) : fc1_.predict(x);
    Matrix<Scalar> y = fc2_.predict(pre.cwiseMax(Scalar(0)));
    if (residual_) y += x;
    return y;
  }

  const Matrix<Scalar>& backward(const ConstMatrixRef<Scalar>& dy,
                                 GradMode mode = GradMode::kParamsAndInput) {
    require_shape(label_, "output gradient", dy, dim_, batch_);
    const Matrix<Scalar>& d_pre = relu_.backward(fc2_.backward(dy, mode));
    const Matrix<Scalar>& d_normed = fc1_.backward(d_pre, mode);
    const Matrix<Scalar>& d_branch = ln_ ? ln_->backward(d_normed, mode) : d_normed;
    if (!residual_) return d_branch;
    input_grad_ = dy + d_branch;
    return input_grad_;
  }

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
  bool residual_;
  Index batch_ = 0;  // batch size of the last forward
  std::optional<LayerNorm<Scalar>> ln_;
  Linear<Scalar> fc1_;
  ReLU<Scalar> relu_;
  Linear<Scalar> fc2_;
  Matrix<Scalar> output_, input_grad_;
};

}  // namespace simba
